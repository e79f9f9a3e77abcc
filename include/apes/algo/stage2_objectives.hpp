// What pi is trained towards in stage 2: the frozen prior (Stage2Prior, or none) and the policy
// objective a method names (objective::LatentLevel, objective::ActionLevel, objective::Sac). Each
// objective computes the policy's loss from pi's forward pass (an actor, algo/stage2_actors.hpp),
// the critic and the prior, with the loss functions of algo/objectives/ (LatentKl, ActionKl,
// Temperature), so apes::Stage2 calls one of them instead of branching on a method's flags.
//
//   objective::LatentLevel   sum_z pi^H(z|x) Q(x, a_z) - beta_0 KL(pi^H || pi^H_0) - beta_u KL_u
//                            over each latent's frozen action (LatentKl): needs a hierarchical
//                            actor and a latent-level prior or none
//   objective::ActionLevel   the reparameterised latents' actions, each term Q - beta_u KL_u
//                            - beta_0 (log pi - log pi_0) (ActionKl), weighed by pi^H (or the one
//                            flat action): an action-level prior or none
//   objective::Sac           the same with alpha log pi and the automatic temperature (RecSAC,
//                            Hier-RecSAC): no prior
#pragma once

#include <array>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "apes/algo/critic.hpp"
#include "apes/algo/objectives/action_kl.hpp"
#include "apes/algo/objectives/latent_kl.hpp"
#include "apes/algo/objectives/temperature.hpp"
#include "apes/algo/stage2_actors.hpp"
#include "apes/algo/stage2_config.hpp"
#include "apes/algo/stage2_types.hpp"
#include "apes/autodiff.hpp"
#include "apes/core/types.hpp"
#include "apes/data.hpp"
#include "apes/nn.hpp"
#include "apes/policy.hpp"

namespace apes::algo {

/// The prior of a method that has none: no parameters, no inputs, nothing saved.
template <class P, class E, int K>
class Stage2Prior {
 public:
  static constexpr bool present = false;
  static constexpr KlLevel level = KlLevel::z;  // unused
  Stage2Prior() = default;
  Stage2Prior(const Stage1Modules*, Rng&, std::string_view) {}
  /// The prior network (this empty stand-in: Stage2::prior()).
  Stage2Prior& net() { return *this; }
  nn::ParameterList<Real> all_parameters() { return {}; }
  void register_inputs(data::Batch<E>&) const {}
  template <class W>
  void save(W&) {}
  template <class C>
  void load(const C&) {}
};

/// The frozen prior pi_0 that stage 1 trained for the method, loaded from its checkpoint.
template <class P, class E, int K>
requires PriorSpec<P>
class Stage2Prior<P, E, K> {
  static constexpr bool is_flat = requires { typename P::flat; };

 public:
  static constexpr bool present = true;
  static constexpr KlLevel level = P::kl_level;
  using Net = PriorNet<P, E, K, Real>;

  /// pi_0's outputs on the update's tape (action level; its parameters are never stepped).
  struct Forward {
    ad::Var<Real> logits, mean, log_std;
  };

  Stage2Prior() = default;
  /// Builds the prior of the method named `method` with stage 1's sizes and loads its parameters
  /// (`<method>.params` in the stage-1 checkpoint; `stage1` must not be null).
  Stage2Prior(const Stage1Modules* stage1, Rng& init, std::string_view method) {
    ModuleConfig high = actor_detail::module(stage1->prior_hidden);
    ModuleConfig low = actor_detail::module(stage1->prior_hidden, stage1->prior_log_std_min,
                                            stage1->prior_log_std_max);
    high.mask_form = low.mask_form = stage1->mask_form;
    high.scale_inputs = low.scale_inputs = stage1->scale_prior_inputs;
    high.drop_validity_flags = low.drop_validity_flags = stage1->drop_prior_flags;
    net_ = Net(high, low, init, std::string(method));
    nn::load_parameters(stage1->checkpoint / (std::string(method) + ".params"),
                        net_.all_parameters());
  }

  Net& net() { return net_; }
  nn::ParameterList<Real> all_parameters() { return net_.all_parameters(); }

  void register_inputs(data::Batch<E>& batch) const {
    if constexpr (is_flat) {
      batch.template add_input<typename P::flat::igf>();
    } else {
      batch.template add_input<typename P::high::igf>();
      if constexpr (requires { typename P::low; }) batch.template add_input<typename P::low::igf>();
    }
  }

  template <class W>
  void save(W& w) {
    w.add_parameters("prior", net_.all_parameters(), nlohmann::json::object());
  }
  template <class C>
  void load(const C& ck) {
    auto p = net_.all_parameters();
    ck.load_parameters("prior", p);
  }

  /// pi^H_0's tape-free latent logits at the batch's rows (a latent-level prior).
  const MatrixR* latent_logits(const data::Batch<E>& batch) requires(P::kl_level == KlLevel::z) {
    return &net_.high().forward(batch.template input<typename P::high::igf>(), ws_);
  }

  /// pi_0's outputs at the batch's rows on the tape (an action-level prior).
  Forward forward(ad::Tape<Real>& tape,
                  const data::Batch<E>& batch) requires(P::kl_level == KlLevel::a) {
    nn::zero_grad(net_.all_parameters());
    Forward f;
    if constexpr (is_flat) {
      const auto h = net_.net().forward(tape, batch.template input<typename P::flat::igf>());
      f.mean = h.mean;
      f.log_std = h.log_std;
    } else {
      auto& mix = net_.mixture();
      f.logits = mix.high().forward(tape, batch.template input<typename P::high::igf>());
      const auto h = mix.low().forward(tape, batch.template input<typename P::low::igf>());
      f.mean = h.mean;
      f.log_std = h.log_std;
    }
    return f;
  }
  /// log pi_0(tanh(u) | x) per row on the tape.
  ad::Var<Real> log_prob(const Forward& f, ad::Var<Real> u) requires(P::kl_level == KlLevel::a) {
    if constexpr (is_flat) {
      return net_.net().distribution().log_prob(f.mean, f.log_std, u);
    } else {
      return mixture_log_prob<Real>(net_.mixture().distribution(), f.logits, f.mean, f.log_std, u);
    }
  }

 private:
  template <class N>
  static auto workspace() {
    if constexpr (requires { typename N::High::Workspace; }) {
      return typename N::High::Workspace{};
    } else {
      return 0;
    }
  }
  Net net_;
  decltype(workspace<Net>()) ws_;
};

/// What a policy objective sees of one update: pi's forward pass and its actor, the prior, the
/// critic, the batch and its valid rows, the noise behind each latent's action (eps) and those
/// actions (a_z, tape-free), the run's settings, the temperature, and two workspaces.
template <class E, class Actor, class Prior>
struct PolicyStepInputs {
  ad::Tape<Real>& tape;
  const ActorForward& f;
  Actor& actor;
  Prior& prior;
  DoubleCritic<Real>& critic;
  const data::Batch<E>& batch;
  const MatrixR& x;  // the critic's input (x_k)
  const MatrixR& valid;
  const std::vector<MatrixR>& eps;
  const std::vector<MatrixR>& az;
  const Stage2Config& config;
  Temperature<Real>& temperature;
  std::array<MatrixR, 2>& lq;
  MatrixR& qz;
  std::string when;  // the update, for fault messages
};

namespace objective_detail {
/// The action-level loss: every latent's (or the one flat) reparameterised action, its term
/// (ActionKl's, or SAC's with the temperature), weighed by pi^H and averaged over valid rows.
template <bool kSac, class E, class Actor, class Prior>
ad::Var<Real> action_level(PolicyStepInputs<E, Actor, Prior>& in, Stage2Losses& losses) {
  static_assert(!Actor::reuses_low_level,
                "a reused (frozen) low level is regularised at the latent level");
  static_assert(!(kSac && Prior::present), "SAC's objective has no prior");
  static_assert(!Prior::present || Prior::level == KlLevel::a,
                "an action-level objective needs an action-level prior");
  auto& t = in.tape;
  const Real alpha = Real(in.temperature.alpha());
  const ActionKl objective{in.config.beta_0, in.config.beta_u, Actor::d};
  std::vector<ad::Var<Real>> terms, logps, qs, logp0s;
  auto prior_f = [&] {
    if constexpr (Prior::present) {
      return in.prior.forward(t, in.batch);
    } else {
      return 0;
    }
  }();
  const auto xin = t.constant(in.x);
  for (int zi = 0; zi < Actor::actions; ++zi) {
    const std::size_t z = static_cast<std::size_t>(zi);
    const ad::Var<Real> u = in.actor.reparameterised(t, in.f, z, in.eps[z]);
    const auto a = ad::tanh(u);
    const auto qv = in.critic.q_fixed(t, ad::concat_cols({xin, a}));
    const auto qmin = ad::minimum(qv[0], qv[1]);
    const ad::Var<Real> logp = in.actor.log_prob(in.f, u);
    ad::Var<Real> term;
    if constexpr (kSac) {
      term = Temperature<Real>::term(qmin, logp, alpha);
    } else if constexpr (Prior::present) {
      const auto logp0 = in.prior.log_prob(prior_f, u);
      term = objective.term(qmin, logp, &logp0);
      logp0s.push_back(logp0);
    } else {
      term = objective.term(qmin, logp, nullptr);
    }
    terms.push_back(term);
    logps.push_back(logp);
    qs.push_back(qmin);
  }
  const ad::Var<Real> total = in.actor.expectation(in.f, terms, in.valid);
  const ad::Var<Real> w = in.actor.constant_weights(t);
  const ad::Var<Real> mean_logp = in.actor.weighted_mean(w, logps, in.valid);
  const ad::Var<Real> mean_q = in.actor.weighted_mean(w, qs, in.valid);
  const double lp = mean_logp.value()(0, 0);
  losses.q_mean = mean_q.value()(0, 0);
  losses.kl_uniform = objective.kl_uniform(lp);
  if constexpr (Prior::present)
    losses.kl_prior = lp - in.actor.weighted_mean(w, logp0s, in.valid).value()(0, 0);
  if constexpr (kSac) losses.alpha = in.temperature.step(lp, in.when);
  return -total;
}
}  // namespace objective_detail

/// The tags a method names its policy objective with (methods/priors.hpp). `loss()` returns the
/// policy's loss on the tape and writes the update's diagnostics into `losses`.
namespace objective {
struct LatentLevel {
  static constexpr KlLevel level = KlLevel::z;
  template <class E, class Actor, class Prior>
  static ad::Var<Real> loss(PolicyStepInputs<E, Actor, Prior>& in, Stage2Losses& losses) {
    static_assert(!Actor::flat, "the latent-level objective needs a hierarchical pi");
    static_assert(!Prior::present || Prior::level == KlLevel::z,
                  "the latent-level objective needs a latent-level prior");
    // Q at each latent's (frozen) action: values only, the gradient flows through pi^H(z|x).
    in.critic.latent_q(false, in.x, std::span<const MatrixR>(in.az), in.lq);
    in.qz = in.lq[0].cwiseMin(in.lq[1]);
    const MatrixR* prior = nullptr;
    if constexpr (Prior::present) prior = in.prior.latent_logits(in.batch);
    const auto v = LatentKl<Actor::K>{in.config.beta_0, in.config.beta_u}(in.tape, in.f.logits,
                                                                          in.qz, prior, in.valid);
    losses.q_mean = v.q_mean;
    losses.kl_uniform = v.kl_uniform;
    if constexpr (Prior::present) losses.kl_prior = v.kl_prior;
    return v.loss;
  }
};
struct ActionLevel {
  static constexpr KlLevel level = KlLevel::a;
  template <class E, class Actor, class Prior>
  static ad::Var<Real> loss(PolicyStepInputs<E, Actor, Prior>& in, Stage2Losses& losses) {
    return objective_detail::action_level<false>(in, losses);
  }
};
struct Sac {
  static constexpr KlLevel level = KlLevel::a;
  template <class E, class Actor, class Prior>
  static ad::Var<Real> loss(PolicyStepInputs<E, Actor, Prior>& in, Stage2Losses& losses) {
    return objective_detail::action_level<true>(in, losses);
  }
};
}  // namespace objective

}  // namespace apes::algo
