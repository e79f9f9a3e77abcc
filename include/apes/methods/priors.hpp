// The paper's ten methods as named compile-time configurations (appendix D, table "Full
// experimental setup"). A method type carries its run-time name, its prior spec (NoPrior for the
// three without one) and its stage-2 shape; the registry (methods/registry.hpp) maps names to
// types. pi^H always sees x_k (the history of the environment's depth, 24 on CorridorMaze and 5 on
// Stack, and the task), pi^L sees s_t.
//
//   name            pi^H_0 input           pi^L_0        KL level   pi^L = pi^L_0   reused in stage
//   2 apes            Attention(x_{t-20:t})  (pi^L)        z          yes             pi^H_0, pi^L
//   apes-h20        x_{t-20:t}             (pi^L)        z          yes             pi^H_0, pi^L
//   apes-h10        x_{t-10:t}             (pi^L)        z          yes             pi^H_0, pi^L
//   apes-h1         x_{t-1:t}              (pi^L)        z          yes             pi^H_0, pi^L
//   apes-s          s_t                    (pi^L)        z          yes             pi^H_0, pi^L
//   apes-no-prior   -                      -             (z)        -               pi^L
//   hier-rec-sac    -                      -             (a)        -               -
//   rec-sac         - (flat pi on x_k)     -             (a)        -               -
//   apes-h1-kl-a    x_{t-1:t}              s_t (own)     a          no              pi^H_0, pi^L_0
//   apes-h1-flat    (flat prior on x_{t-1:t})            a          no              pi^L_0 (flat)
//
// Stage-2 composition (Composition<actor, objective>): pi's shape (algo/stage2_actors.hpp:
// FrozenLow, pi^L comes frozen from stage 1 so only pi^H learns; Hierarchical, a new pi^H pi^L;
// Flat, one tanh Gaussian on x_k) and the policy objective (algo/stage2_objectives.hpp:
// LatentLevel, exact over z; ActionLevel, reparameterised actions; Sac, with the automatic
// temperature). The flags reuses_low_level, flat_policy and kl_level follow from the two. The
// methods without a learnt prior regularise against the uniform prior at their level, or are SAC
// (docs/stage2.md).
#pragma once

#include <cstddef>
#include <string_view>
#include <type_traits>

#include "apes/algo/stage2_actors.hpp"
#include "apes/algo/stage2_objectives.hpp"
#include "apes/dist/categorical.hpp"
#include "apes/dist/tanh_gaussian.hpp"
#include "apes/igf/inputs.hpp"
#include "apes/policy/spec.hpp"

namespace apes::methods {

/// The latent of every hierarchical module (appendix D: "a categorical latent space of size 10").
using Latent = Categorical<10>;

/// pi = pi^H(z | x_{t-D:t}, k) pi^L(a | s_t, z) with pi^H's history depth D, which is the
/// environment's (appendix D, table "Behavioural Cloning Setup": 24 on CorridorMaze, 5 on Stack;
/// the critic of stage 2 sees the same input).
template <std::size_t D>
using PolicyOfDepth = policy<HighLevel<Latent, igf::Full<D>>, LowLevel<Tanh, igf::State>>;
/// RecSAC's flat policy of depth D: one tanh Gaussian on x_k.
template <std::size_t D>
using FlatPolicyOfDepth = Flat<Tanh, igf::Full<D>>;

/// The prior of a method that has none (it regularises against the uniform prior).
struct NoPrior {
  static constexpr KlLevel kl_level = KlLevel::z;  // unused; the method's own kl_level counts
};

/// A method's stage-2 composition: pi's shape (an actor tag) and its policy objective, with the
/// flags that describe them (for tables and plans; the trainer reads the two types).
template <class Actor, class Objective>
struct Composition {
  using actor = Actor;
  using objective = Objective;
  static constexpr bool reuses_low_level = Actor::reuses_low_level;
  static constexpr bool flat_policy = Actor::flat;
  static constexpr KlLevel kl_level = Objective::level;
};

namespace detail {
/// A method with a prior shared with pi^L: KL over z, pi^L reused.
using LatentTransfer = Composition<algo::actor::FrozenLow, algo::objective::LatentLevel>;
/// A method regularised at the action level with a new pi^H pi^L.
using ActionTransfer = Composition<algo::actor::Hierarchical, algo::objective::ActionLevel>;
/// SAC on a new pi^H pi^L (Hier-RecSAC).
using HierSac = Composition<algo::actor::Hierarchical, algo::objective::Sac>;
/// SAC on a flat pi (RecSAC).
using FlatSac = Composition<algo::actor::Flat, algo::objective::Sac>;
}  // namespace detail

struct Apes : detail::LatentTransfer {
  static constexpr std::string_view name = "apes";
  using prior = SharedLowLevelPrior<HighLevel<Latent, igf::Attention<igf::History<20>>>>;
};
struct ApesH20 : detail::LatentTransfer {
  static constexpr std::string_view name = "apes-h20";
  using prior = SharedLowLevelPrior<HighLevel<Latent, igf::History<20>>>;
};
struct ApesH10 : detail::LatentTransfer {
  static constexpr std::string_view name = "apes-h10";
  using prior = SharedLowLevelPrior<HighLevel<Latent, igf::History<10>>>;
};
struct ApesH1 : detail::LatentTransfer {
  static constexpr std::string_view name = "apes-h1";
  using prior = SharedLowLevelPrior<HighLevel<Latent, igf::History<1>>>;
};
struct ApesS : detail::LatentTransfer {
  static constexpr std::string_view name = "apes-s";
  using prior = SharedLowLevelPrior<HighLevel<Latent, igf::State>>;
};
struct ApesH1KlA : detail::ActionTransfer {
  static constexpr std::string_view name = "apes-h1-kl-a";
  using prior = OwnLowLevelPrior<HighLevel<Latent, igf::History<1>>, LowLevel<Tanh, igf::State>>;
};
struct ApesH1Flat : detail::ActionTransfer {
  static constexpr std::string_view name = "apes-h1-flat";
  using prior = FlatPrior<Flat<Tanh, igf::History<1>>>;
};

struct ApesNoPrior : detail::LatentTransfer {
  static constexpr std::string_view name = "apes-no-prior";
  using prior = NoPrior;
};
struct HierRecSac : detail::HierSac {
  static constexpr std::string_view name = "hier-rec-sac";
  using prior = NoPrior;
};
struct RecSac : detail::FlatSac {
  static constexpr std::string_view name = "rec-sac";
  using prior = NoPrior;
};

/// Whether method M has a learnt prior (and so needs a stage-1 run).
template <class M>
inline constexpr bool has_prior_v = !std::is_same_v<typename M::prior, NoPrior>;
/// Whether method M needs a stage-1 run (a prior or a reused low level).
template <class M>
inline constexpr bool needs_stage1_v = has_prior_v<M> || M::reuses_low_level;

/// A compile-time list of methods.
template <class... M>
struct List {
  static constexpr std::size_t size = sizeof...(M);
};

/// The priors stage 1 trains in one run, in the order of result.json.
using Stage1Priors = List<Apes, ApesH20, ApesH10, ApesH1, ApesS, ApesH1KlA, ApesH1Flat>;

/// Every method of the paper (Tables 2 and 3), in the order of Table 2 then Table 3, as an X-macro:
/// APES_METHODS(X, ...) expands to X(Apes, ...) X(ApesH20, ...) ..., the extra arguments passed on.
/// methods::All below and the build's lists of precompiled trainers (apes/paper/corridor.hpp,
/// precompiled/stack.hpp) are made from it, so that a method added here is in all of them.
// clang-format off
#define APES_METHODS(X, ...)                                                                    \
  X(Apes, __VA_ARGS__) X(ApesH20, __VA_ARGS__) X(ApesH10, __VA_ARGS__) X(ApesH1, __VA_ARGS__)   \
  X(ApesS, __VA_ARGS__) X(ApesNoPrior, __VA_ARGS__) X(HierRecSac, __VA_ARGS__)                  \
  X(RecSac, __VA_ARGS__) X(ApesH1KlA, __VA_ARGS__) X(ApesH1Flat, __VA_ARGS__)
// clang-format on

namespace detail {
template <class First, class... M>
using ListAfter = List<M...>;
}  // namespace detail

#define APES_METHOD_LISTED(M, ...) , M
/// Every method of the paper (APES_METHODS).
using All = detail::ListAfter<void APES_METHODS(APES_METHOD_LISTED, )>;
#undef APES_METHOD_LISTED

}  // namespace apes::methods
