// Stage 2's objective for pi^H regularised at the latent level (APES and its H/S variants,
// Hier-KL without a prior): maximise, over the batch's valid rows,
//
//   E_{z ~ pi^H(.|x)} [Q(x, a_z)] - beta_0 KL(pi^H || pi^H_0) - beta_u KL(pi^H || uniform)
//
// with a_z each latent's (frozen) action, so the gradient reaches pi^H only through its
// categorical. Without a prior the KL to the uniform categorical takes the prior's weight too
// (beta_u + beta_0: the prior is then uniform). The loss is the negated objective.
#pragma once

#include "apes/autodiff.hpp"
#include "apes/core/math.hpp"
#include "apes/core/types.hpp"
#include "apes/dist/categorical.hpp"

namespace apes::algo {

template <int K>
struct LatentKl {
  double beta_0 = 1e-2;  ///< weight of KL(pi^H || pi^H_0) (Stage2Config::beta_0)
  double beta_u = 1e-2;  ///< weight of KL(pi^H || uniform) (Stage2Config::beta_u)

  struct Value {
    ad::Var<Real> loss;     ///< 1 x 1, to be minimised
    double q_mean = 0;      ///< E_z[Q] over valid rows
    double kl_uniform = 0;  ///< KL(pi^H || uniform), nats
    double kl_prior = 0;    ///< KL(pi^H || pi^H_0), nats (0 without a prior)
  };

  /// `logits`: pi^H's (rows x K, on the tape); `q_values`: Q at each latent's action (rows x K,
  /// a constant); `prior_logits`: pi^H_0's (rows x K, a constant), or nullptr without a prior.
  Value operator()(ad::Tape<Real>& t, ad::Var<Real> logits, const MatrixR& q_values,
                   const MatrixR* prior_logits, const MatrixR& valid) const {
    const auto q = ad::softmax_rows(logits);
    const auto logq = ad::log_softmax_rows(logits);
    const auto expected_q = ad::masked_mean(ad::row_sum(q * t.var(t.push_view(q_values))), valid);
    const auto kl_u = ad::masked_mean(ad::row_sum(q * logq), valid) + math::log(Real(K));
    Value v;
    double w_u = beta_u;
    v.loss = -expected_q;
    if (prior_logits != nullptr) {
      const auto kl0 =
          ad::masked_mean(Categorical<K>::kl(logits, t.var(t.push_view(*prior_logits))), valid);
      v.loss = v.loss + kl0 * Real(beta_0);
      v.kl_prior = kl0.value()(0, 0);
    } else {
      w_u += beta_0;
    }
    v.loss = v.loss + kl_u * Real(w_u);
    v.q_mean = expected_q.value()(0, 0);
    v.kl_uniform = kl_u.value()(0, 0);
    return v;
  }
};

}  // namespace apes::algo
