// Stage 2's objective for a policy regularised at the action level (the flat and mixture priors,
// Hier-KL/flat-KL without one): for each latent's reparameterised action u_z = mu_z + sigma_z eps
// and a_z = tanh(u_z), the term to maximise is
//
//   min_i Q_i(x, a_z) - beta_u KL_u - beta_0 (log pi(u_z) - log pi_0(u_z)),
//   KL_u = log pi(a_z) + d ln 2     (one sample of the KL to the uniform density 2^-d on the
//                                    action box (-1, 1)^d; log pi(a_z) includes tanh's Jacobian),
//
// without the prior's part when the method has none; the trainer weighs the terms by pi^H(z|x)
// and averages over valid rows. SAC methods use Temperature::term instead.
#pragma once

#include <numbers>

#include "apes/autodiff.hpp"
#include "apes/core/types.hpp"

namespace apes::algo {

struct ActionKl {
  double beta_0 = 1e-2;  ///< weight of KL(pi || pi_0) (Stage2Config::beta_0)
  double beta_u = 1e-2;  ///< weight of KL(pi || uniform) (Stage2Config::beta_u)
  Index action_dim = 1;  ///< d

  /// KL to the uniform from a mean log-density: log pi + d ln 2.
  double kl_uniform(double mean_logp) const {
    return mean_logp + double(action_dim) * std::numbers::ln2;
  }

  /// One latent's term (rows x 1). `logp0` is log pi_0(u_z), or nullptr without a prior.
  ad::Var<Real> term(ad::Var<Real> q, ad::Var<Real> logp, const ad::Var<Real>* logp0) const {
    const auto kl_u = logp + Real(double(action_dim) * std::numbers::ln2);
    ad::Var<Real> t = q - kl_u * Real(beta_u);
    if (logp0 != nullptr) t = t - (logp - *logp0) * Real(beta_0);
    return t;
  }
};

}  // namespace apes::algo
