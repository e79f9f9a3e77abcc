// Stage 1's loss for a prior pi_0 (the paper's eq. 3): distil the cloned policy pi into pi_0,
//
//   L(pi_0) = beta_0 KL(pi || pi_0) + alpha_m H(m)      (the entropy term only for a masked IGF),
//
// with the KL averaged over the batch's valid rows and pi held fixed (a constant target).
//   - latent level (APES and its H/S variants): the exact KL between pi^H's and pi^H_0's
//     categoricals over K latents, latent_kl();
//   - action level (the flat and mixture priors): E_{z ~ pi^H} E_{u ~ pi^L(.|z)} [log pi(u) -
//     log pi_0(u)], estimated from one u per latent and row, action_kl().
// Stage 1 trains every prior of a run with this type; benchmarks/attention_prior.hpp times it.
#pragma once

#include <vector>

#include "apes/autodiff.hpp"
#include "apes/core/types.hpp"
#include "apes/dist/categorical.hpp"

namespace apes::algo {

struct PriorDistillation {
  double beta_0 = 1;    ///< weight of the KL (Stage1Config::beta_0)
  double alpha_m = 0;   ///< weight of the mask's entropy H(m) in nats (Stage1Config::alpha_m)

  /// KL(pi^H || pi^H_0) at the latent level, 1 x 1: the masked mean over `valid` rows of the
  /// exact KL between softmax(pi_logits) (a constant, rows x K) and softmax(prior_logits).
  template <int K>
  static ad::Var<Real> latent_kl(ad::Tape<Real>& t, const MatrixR& pi_logits,
                                 ad::Var<Real> prior_logits, const MatrixR& valid) {
    return ad::masked_mean(Categorical<K>::kl(t.var(t.push_view(pi_logits)), prior_logits), valid);
  }

  /// KL(pi || pi_0) at the action level, 1 x 1: `prior_logp` holds log pi_0(u_z) per latent z
  /// (rows x 1 each), `pi_weights` pi^H(z|x) (rows x K), `pi_logp_weighted` sum_z pi^H(z|x)
  /// log pi(u_z) (rows x 1); both of pi are constants.
  static ad::Var<Real> action_kl(ad::Tape<Real>& t, const MatrixR& pi_weights,
                                 const MatrixR& pi_logp_weighted,
                                 const std::vector<ad::Var<Real>>& prior_logp,
                                 const MatrixR& valid) {
    const auto cross = ad::row_sum(t.var(t.push_view(pi_weights)) * ad::concat_cols(prior_logp));
    return ad::masked_mean(t.var(t.push_view(pi_logp_weighted)) - cross, valid);
  }

  /// beta_0 KL, for a prior without a mask.
  ad::Var<Real> loss(ad::Var<Real> kl) const { return kl * Real(beta_0); }

  /// beta_0 KL + alpha_m H(m) for a prior whose IGF has a mask (igf::Mask or anything with
  /// entropy(tape) giving H(m) in nats on the tape). The KL is recorded first, then the entropy.
  template <class Mask>
  ad::Var<Real> loss(ad::Tape<Real>& t, ad::Var<Real> kl, Mask& mask) const {
    const ad::Var<Real> weighted = loss(kl);
    return weighted + mask.entropy(t) * Real(alpha_m);
  }
};

}  // namespace apes::algo
