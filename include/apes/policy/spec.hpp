// Compile-time descriptions of policies and priors (the paper's figure 1 and appendix D table
// "Full experimental setup"). A spec is an empty type naming a module's distribution and its
// information gating function; policy/modules.hpp turns a spec and an environment into networks.
//
//   apes::policy<apes::HighLevel<apes::Categorical<10>>, apes::LowLevel<apes::Tanh>>
//       pi = pi^H(z | x_k) pi^L(a | s_t, z): pi^H sees igf::Full<24> (history and task),
//       pi^L sees igf::State (the default IGFs).
//   apes::HighLevel<apes::Categorical<10>, apes::igf::Attention<apes::igf::History<20>>>
//       APES's high-level prior pi^H_0.
//   apes::Flat<apes::Tanh, apes::igf::History<1>>
//       a flat prior (APES-H1-flat).
//
// Priors (what stage 1 distils and stage 2 reuses):
//   SharedLowLevelPrior<HighLevel<...>>   pi_0 = pi^H_0 pi^L: shares the policy's low level,
//                                         KL at the latent level (exact categorical KL, A.2);
//   OwnLowLevelPrior<HighLevel<...>, LowLevel<...>>
//                                         its own low level, KL at the action level (sampled);
//   FlatPrior<Flat<...>>                  flat, KL at the action level (sampled).
// Reused modules see no task id (appendix D.1): a prior or low level whose IGF is Full does not
// satisfy the constraints, nor does an attention mask over None, nor a shared low level under a
// flat prior. Each is a compile error naming the unsatisfied concept.
#pragma once

#include <string_view>
#include <type_traits>

#include "apes/dist/categorical.hpp"
#include "apes/dist/tanh_gaussian.hpp"
#include "apes/igf/inputs.hpp"

namespace apes {

namespace policy_detail {
template <class D>
struct is_categorical : std::false_type {};
template <int K>
struct is_categorical<Categorical<K>> : std::true_type {};
}  // namespace policy_detail

/// A distribution over the discrete latent z (the paper uses Categorical<10>).
template <class D>
concept LatentDistribution = policy_detail::is_categorical<D>::value;

/// A distribution over continuous actions (the tanh-squashed Gaussian of SAC).
template <class D>
concept ActionDistribution = std::same_as<D, Tanh>;

/// The high level pi^H(z | IGF(x_k)): an MLP from the IGF's input to the latent's logits.
template <LatentDistribution D, igf::Igf G = igf::Full<>>
struct HighLevel {
  using distribution = D;
  using igf = G;
  static constexpr int latents = static_cast<int>(D::size);
};

/// The low level pi^L(a | IGF(x), z): one MLP giving every latent's mean and log-std at once.
/// It is reused across tasks, so it may not see the task (appendix D.1).
template <ActionDistribution D = Tanh, igf::Reusable G = igf::State>
requires igf::HasInput<G>
struct LowLevel {
  using distribution = D;
  using igf = G;
};

/// A flat (non-hierarchical) action distribution pi(a | IGF(x)).
template <ActionDistribution D, igf::Igf G>
requires igf::HasInput<G>
struct Flat {
  using distribution = D;
  using igf = G;
};

namespace policy_detail {
template <class T>
struct is_high : std::false_type {};
template <class D, class G>
struct is_high<HighLevel<D, G>> : std::true_type {};
template <class T>
struct is_low : std::false_type {};
template <class D, class G>
struct is_low<LowLevel<D, G>> : std::true_type {};
template <class T>
struct is_flat : std::false_type {};
template <class D, class G>
struct is_flat<Flat<D, G>> : std::true_type {};
}  // namespace policy_detail

template <class T>
concept HighLevelSpec = policy_detail::is_high<T>::value;
template <class T>
concept LowLevelSpec = policy_detail::is_low<T>::value;
template <class T>
concept FlatSpec = policy_detail::is_flat<T>::value;

/// The hierarchical policy pi(a | x_k) = sum_z pi^H(z | x_k) pi^L(a | s_t, z) (section 2.1).
template <HighLevelSpec H, LowLevelSpec L>
struct policy {
  using high = H;
  using low = L;
  static constexpr int latents = H::latents;
};

/// Which level a prior's KL is taken at (appendix D, "KL level").
enum class KlLevel { z, a };

constexpr std::string_view to_string(KlLevel l) { return l == KlLevel::z ? "z" : "a"; }

/// A module reused across tasks: a spec whose IGF sees no task id.
template <class T>
concept ReusableHighLevel = HighLevelSpec<T> && igf::Reusable<typename T::igf>;
template <class T>
concept ReusableFlat = FlatSpec<T> && igf::Reusable<typename T::igf>;

/// pi_0 = pi^H_0 pi^L with the policy's own low level (pi^L = pi^L_0): KL at z.
template <ReusableHighLevel H>
struct SharedLowLevelPrior {
  using high = H;
  using igf = typename H::igf;  // the prior's gating function (its mask, its entropy)
  static constexpr KlLevel kl_level = KlLevel::z;
  static constexpr bool attentive = ::apes::igf::Attentive<typename H::igf>;
};

/// pi_0 = pi^H_0 pi^L_0 with a low level of its own: KL at the action level.
template <ReusableHighLevel H, LowLevelSpec L>
struct OwnLowLevelPrior {
  using high = H;
  using low = L;
  using igf = typename H::igf;
  static constexpr KlLevel kl_level = KlLevel::a;
  static constexpr bool attentive = ::apes::igf::Attentive<typename H::igf>;
};

/// A flat prior pi_0(a | IGF(x)): KL at the action level.
template <ReusableFlat F>
struct FlatPrior {
  using flat = F;
  using igf = typename F::igf;
  static constexpr KlLevel kl_level = KlLevel::a;
  static constexpr bool attentive = ::apes::igf::Attentive<typename F::igf>;
};

namespace policy_detail {
template <class T>
struct is_prior : std::false_type {};
template <class H>
struct is_prior<SharedLowLevelPrior<H>> : std::true_type {};
template <class H, class L>
struct is_prior<OwnLowLevelPrior<H, L>> : std::true_type {};
template <class F>
struct is_prior<FlatPrior<F>> : std::true_type {};
}  // namespace policy_detail

template <class T>
concept PriorSpec = policy_detail::is_prior<T>::value;

}  // namespace apes
