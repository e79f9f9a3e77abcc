// The paper's methods as named compile-time configurations (appendix D, table "Full experimental
// setup"): the stage-1 priors and the policy they distil. A method type carries its run-time
// name and its prior spec; the registry (methods/registry.hpp) maps names to types.
//
//   name            pi^H_0 input           pi^L_0        KL level   pi^L = pi^L_0
//   apes            Attention(x_{t-20:t})  (pi^L)        z          yes
//   apes-h20        x_{t-20:t}             (pi^L)        z          yes
//   apes-h10        x_{t-10:t}             (pi^L)        z          yes
//   apes-h1         x_{t-1:t}              (pi^L)        z          yes
//   apes-s          s_t                    (pi^L)        z          yes
//   apes-h1-kl-a    x_{t-1:t}              s_t (own)     a          no
//   apes-h1-flat    (flat prior on x_{t-1:t})            a          no
#pragma once

#include <string_view>

#include "apes/dist/categorical.hpp"
#include "apes/dist/tanh_gaussian.hpp"
#include "apes/igf/inputs.hpp"
#include "apes/policy/spec.hpp"

namespace apes::methods {

/// The latent of every hierarchical module (appendix D: "a categorical latent space of size 10").
using Latent = Categorical<10>;

/// pi = pi^H(z | x_{t-24:t}, k) pi^L(a | s_t, z) (CorridorMaze's pi^H depth 24).
using Policy = policy<HighLevel<Latent, igf::Full<24>>, LowLevel<Tanh, igf::State>>;

struct Apes {
  static constexpr std::string_view name = "apes";
  using prior = SharedLowLevelPrior<HighLevel<Latent, igf::Attention<igf::History<20>>>>;
};
struct ApesH20 {
  static constexpr std::string_view name = "apes-h20";
  using prior = SharedLowLevelPrior<HighLevel<Latent, igf::History<20>>>;
};
struct ApesH10 {
  static constexpr std::string_view name = "apes-h10";
  using prior = SharedLowLevelPrior<HighLevel<Latent, igf::History<10>>>;
};
struct ApesH1 {
  static constexpr std::string_view name = "apes-h1";
  using prior = SharedLowLevelPrior<HighLevel<Latent, igf::History<1>>>;
};
struct ApesS {
  static constexpr std::string_view name = "apes-s";
  using prior = SharedLowLevelPrior<HighLevel<Latent, igf::State>>;
};
struct ApesH1KlA {
  static constexpr std::string_view name = "apes-h1-kl-a";
  using prior = OwnLowLevelPrior<HighLevel<Latent, igf::History<1>>, LowLevel<Tanh, igf::State>>;
};
struct ApesH1Flat {
  static constexpr std::string_view name = "apes-h1-flat";
  using prior = FlatPrior<Flat<Tanh, igf::History<1>>>;
};

/// A compile-time list of methods.
template <class... M>
struct List {
  static constexpr std::size_t size = sizeof...(M);
};

/// The priors stage 1 trains in one run, in the order of result.json.
using Stage1Priors = List<Apes, ApesH20, ApesH10, ApesH1, ApesS, ApesH1KlA, ApesH1Flat>;

}  // namespace apes::methods
