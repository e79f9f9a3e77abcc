// apes::PriorNet: the networks of a prior spec (policy/spec.hpp). Stage 1 distils every prior
// from the same policy pi with gradients stopped from prior to policy (section 4.1); stage 2
// freezes and reuses them.
//
//   SharedLowLevelPrior<H>       pi^H_0 only: pi_0 = pi^H_0 pi^L uses the policy's low level, so
//                                KL(pi || pi_0) <= KL(pi^H || pi^H_0), exact (appendix A.2).
//   OwnLowLevelPrior<H, L>       pi^H_0 and pi^L_0: an exact mixture of its own.
//   FlatPrior<F>                 one tanh Gaussian.
// mask_entropy_log10() is H(m) in log10 units (Table 4) of the prior's gating function (the
// high level's for a hierarchical prior): the learnt mask's, or log10 of the number of
// dimensions a hard IGF keeps.
#pragma once

#include <string>

#include "apes/autodiff.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/policy/hierarchical.hpp"
#include "apes/policy/modules.hpp"
#include "apes/policy/spec.hpp"

namespace apes {

template <PriorSpec P, Environment E, int K, class S = Real>
class PriorNet;

template <class H, Environment E, int K, class S>
class PriorNet<SharedLowLevelPrior<H>, E, K, S> {
  static_assert(H::latents == K,
                "a prior that shares the policy's low level needs the policy's latent size K");

 public:
  using Spec = SharedLowLevelPrior<H>;
  using High = HighLevelNet<H, E, S>;
  using HighIgf = typename H::igf;
  static constexpr KlLevel kl_level = KlLevel::z;
  static constexpr bool attentive = High::attentive;

  PriorNet() = default;
  PriorNet(const ModuleConfig& high_config, const ModuleConfig& /*low_config*/, Rng& rng,
           const std::string& name)
      : high_(high_config, rng, name + "_h") {}

  High& high() { return high_; }
  const High& high() const { return high_; }
  nn::ParameterList<S> parameters() { return high_.parameters(); }
  nn::ParameterList<S> mask_parameters() { return high_.mask_parameters(); }
  nn::ParameterList<S> all_parameters() { return high_.all_parameters(); }
  double mask_entropy_log10() const { return high_.mask_entropy_log10(); }

 private:
  High high_;
};

template <class H, class L, Environment E, int K, class S>
class PriorNet<OwnLowLevelPrior<H, L>, E, K, S> {
 public:
  using Spec = OwnLowLevelPrior<H, L>;
  using Mixture = HierarchicalPolicy<policy<H, L>, E, S>;
  using HighIgf = typename H::igf;
  using LowIgf = typename L::igf;
  static constexpr KlLevel kl_level = KlLevel::a;
  static constexpr bool attentive = Mixture::High::attentive;

  PriorNet() = default;
  PriorNet(const ModuleConfig& high_config, const ModuleConfig& low_config, Rng& rng,
           const std::string& name)
      : mix_(high_config, low_config, rng, name) {}

  Mixture& mixture() { return mix_; }
  const Mixture& mixture() const { return mix_; }
  typename Mixture::High& high() { return mix_.high(); }
  const typename Mixture::High& high() const { return mix_.high(); }
  nn::ParameterList<S> parameters() { return mix_.parameters(); }
  nn::ParameterList<S> mask_parameters() {
    return nn::concat(mix_.high().mask_parameters(), mix_.low().mask_parameters());
  }
  nn::ParameterList<S> all_parameters() { return mix_.all_parameters(); }
  double mask_entropy_log10() const { return mix_.high().mask_entropy_log10(); }

 private:
  Mixture mix_;
};

template <class F, Environment E, int K, class S>
class PriorNet<FlatPrior<F>, E, K, S> {
 public:
  using Spec = FlatPrior<F>;
  using Net = FlatNet<F, E, S>;
  using Igf = typename F::igf;
  static constexpr KlLevel kl_level = KlLevel::a;
  static constexpr bool attentive = Net::attentive;

  PriorNet() = default;
  /// A flat prior has one module; it takes the low-level configuration (action distribution).
  PriorNet(const ModuleConfig& /*high_config*/, const ModuleConfig& low_config, Rng& rng,
           const std::string& name)
      : net_(low_config, rng, name) {}

  Net& net() { return net_; }
  const Net& net() const { return net_; }
  nn::ParameterList<S> parameters() { return net_.parameters(); }
  nn::ParameterList<S> mask_parameters() { return net_.mask_parameters(); }
  nn::ParameterList<S> all_parameters() { return net_.all_parameters(); }
  double mask_entropy_log10() const { return net_.mask_entropy_log10(); }

 private:
  Net net_;
};

}  // namespace apes
