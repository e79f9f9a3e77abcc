// apes::HierarchicalPolicy: pi(a | x_k) = sum_z pi^H(z | IGF_H(x_k)) pi^L(a | IGF_L(x), z)
// (section 2.1), with the latent marginalised exactly (appendix A.2: "explicitly marginalising
// over, rather than using sampling approximations"):
//
//   log pi(tanh(u) | x) = logsumexp_z( log pi^H(z | x) + log N(u; mu_z, sigma_z) )
//                         - log|d tanh(u)/du|                       (dist/mixture.hpp)
//
// Actions: the tanh output a in [-1, 1]^d is mapped affinely onto the environment's box
// (policy/action_map.hpp). Deterministic evaluation takes the most likely z and tanh(mu_z).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <span>
#include <string>

#include "apes/autodiff.hpp"
#include "apes/core/math.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/dist/categorical.hpp"
#include "apes/dist/mixture.hpp"
#include "apes/dist/tanh_gaussian.hpp"
#include "apes/policy/modules.hpp"
#include "apes/policy/spec.hpp"

namespace apes {

/// Exact mixture log-density log pi(tanh(u)) (n x 1) from high-level logits (n x K) and the low
/// level's packed heads (each n x K d), on the tape.
template <class S>
ad::Var<S> mixture_log_prob(const Tanh& dist, ad::Var<S> logits,
                            const GaussianHeads<ad::Var<S>>& heads, ad::Var<S> u) {
  return mixture_log_prob<S>(dist, logits, heads.mean, heads.log_std, u);
}

/// Tape-free: the same from a packed low-level output (n x 2 K d: means, then log-stds).
template <class S>
Matrix<S> mixture_log_prob_packed(const Tanh& dist, const Matrix<S>& logits, const Matrix<S>& heads,
                                  const Matrix<S>& u) {
  const Index w = heads.cols() / 2;
  const Matrix<S> mean = heads.leftCols(w), log_std = heads.rightCols(w);
  return mixture_log_prob<S>(dist, logits, mean, log_std, u);
}

/// Tape-free and allocation-free: log pi(tanh(u)) for row `row` of high-level logits (n x K) and a
/// packed low-level output (n x 2 K d), at the pre-squash u (d values).
template <class S>
S mixture_log_prob_packed_row(const Tanh& dist, const Matrix<S>& logits, const Matrix<S>& heads,
                              Index row, std::span<const S> u) {
  const Index k = logits.cols(), d = static_cast<Index>(u.size()), w = heads.cols() / 2;
  S lmax = logits(row, 0);
  for (Index z = 1; z < k; ++z) lmax = std::max(lmax, logits(row, z));
  S norm = 0;
  for (Index z = 0; z < k; ++z) norm += math::exp(logits(row, z) - lmax);
  const S log_norm = lmax + math::log(norm);
  S best = -std::numeric_limits<S>::infinity();
  S terms[64];
  check(k <= 64, "mixture_log_prob_packed_row supports at most 64 latents");
  for (Index z = 0; z < k; ++z) {
    S t = logits(row, z) - log_norm;
    for (Index j = 0; j < d; ++j) {
      const S ls = dist.clip_log_std(heads(row, w + z * d + j));
      const S e = (u[static_cast<std::size_t>(j)] - heads(row, z * d + j)) * math::exp(-ls);
      t += S(-0.5) * e * e - ls - math::half_log_2pi<S>;
    }
    terms[z] = t;
    best = std::max(best, t);
  }
  S sum = 0;
  for (Index z = 0; z < k; ++z) sum += math::exp(terms[z] - best);
  S corr = 0;
  for (Index j = 0; j < d; ++j) corr += dist::detail::log_dtanh(u[static_cast<std::size_t>(j)]);
  return best + math::log(sum) - corr;
}

/// Draws (or, deterministic, takes the mode of) u ~ pi^L(. | z) for row `row` of a packed
/// low-level output, writing d values into u. Allocation-free.
template <class S>
void sample_component(const Tanh& dist, const Matrix<S>& heads, Index row, Index z,
                      bool deterministic, Rng& rng, std::span<S> u) {
  const Index d = static_cast<Index>(u.size());
  const Index w = heads.cols() / 2;
  for (Index j = 0; j < d; ++j) {
    const S mean = heads(row, z * d + j);
    if (deterministic) {
      u[static_cast<std::size_t>(j)] = mean;
    } else {
      const S sigma = math::exp(dist.clip_log_std(heads(row, w + z * d + j)));
      u[static_cast<std::size_t>(j)] = mean + sigma * static_cast<S>(rng.normal());
    }
  }
}

template <class P, Environment E, class S = Real>
class HierarchicalPolicy;

template <class H, class L, Environment E, class S>
class HierarchicalPolicy<policy<H, L>, E, S> {
 public:
  using Spec = policy<H, L>;
  static constexpr int latents = H::latents;
  static constexpr Index action_dim = static_cast<Index>(E::action_dim);
  using High = HighLevelNet<H, E, S>;
  using Low = LowLevelNet<L, E, latents, S>;

  struct Workspace {
    typename High::Workspace high;
    typename Low::Workspace low;
  };

  HierarchicalPolicy() = default;
  HierarchicalPolicy(const ModuleConfig& high_config, const ModuleConfig& low_config, Rng& rng,
                     const std::string& name = "pi")
      : high_(high_config, rng, name + "_h"), low_(low_config, rng, name + "_l") {}

  High& high() { return high_; }
  const High& high() const { return high_; }
  Low& low() { return low_; }
  const Low& low() const { return low_; }
  const Tanh& distribution() const { return low_.distribution(); }

  /// log pi(tanh(u) | x) per row (n x 1) on the tape; xh and xl are the two levels' inputs.
  ad::Var<S> log_prob(ad::Tape<S>& tape, const Matrix<S>& xh, const Matrix<S>& xl, ad::Var<S> u) {
    return mixture_log_prob(distribution(), high_.forward(tape, xh), low_.forward(tape, xl), u);
  }
  /// Tape-free log pi(tanh(u) | x) per row.
  Matrix<S> log_prob(const Matrix<S>& xh, const Matrix<S>& xl, const Matrix<S>& u,
                     Workspace& ws) const {
    const Matrix<S>& logits = high_.forward(xh, ws.high);
    return mixture_log_prob_packed(distribution(), logits, low_.forward(xl, ws.low), u);
  }

  /// One action for row 0 of xh, xl (batch 1, tape-free): z ~ pi^H (or its mode), u ~ pi^L(z)
  /// (or its mean). Writes the pre-squash u (d values) and returns z. Allocation-free after the
  /// first call.
  Index act(const Matrix<S>& xh, const Matrix<S>& xl, bool deterministic, Rng& rng, Workspace& ws,
            std::span<S> u) const {
    const Matrix<S>& logits = high_.forward(xh, ws.high);
    const Index z = deterministic ? Categorical<latents>::mode(logits, 0)
                                  : Categorical<latents>::sample(logits, 0, rng);
    sample_component(distribution(), low_.forward(xl, ws.low), 0, z, deterministic, rng, u);
    return z;
  }

  nn::ParameterList<S> parameters() { return nn::concat(high_.parameters(), low_.parameters()); }
  nn::ParameterList<S> all_parameters() {
    return nn::concat(high_.all_parameters(), low_.all_parameters());
  }

 private:
  High high_;
  Low low_;
};

}  // namespace apes
