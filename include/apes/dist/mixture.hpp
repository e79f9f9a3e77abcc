// The log-density of a tanh-squashed Gaussian mixture over a categorical latent: the marginal
// action density of a hierarchical policy pi(a) = sum_z pi^H(z) pi^L(a | z) (section 3, with a
// shared tanh squashing in every component):
//
//   log pi(a) = logsumexp_z( log pi^H(z) + log N(u; mu_z, sigma_z) ) - log|d tanh(u)/du|
//
// with u = atanh(a) the pre-squash action; the correction is subtracted once because every
// component squashes through the same tanh. The latent is marginalised exactly.
//
// Inputs (batched, n rows): `logits` n x K of pi^H (normalised here with log-softmax, which leaves
// log-probabilities unchanged, so either may be passed); component z's mean and log-std either as
// K separate n x d matrices, or packed side by side in one n x (K d) matrix (component z in columns
// [z d, (z + 1) d)); `u` n x d. The result is n x 1. Log-stds are clipped by the Tanh's bounds.
#pragma once

#include <cmath>
#include <limits>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include "apes/autodiff.hpp"
#include "apes/core/error.hpp"
#include "apes/core/math.hpp"
#include "apes/core/types.hpp"
#include "apes/dist/tanh_gaussian.hpp"

namespace apes {

namespace dist::detail {
inline void check_mixture(Index n, Index k, std::size_t means, std::size_t log_stds) {
  if (static_cast<Index>(means) != k || static_cast<Index>(log_stds) != k)
    throw Error("mixture_log_prob: " + std::to_string(k) + " logit columns but " +
                std::to_string(means) + " means and " + std::to_string(log_stds) + " log-stds");
  if (n < 1 || k < 1) throw Error("mixture_log_prob: empty batch or no components");
}
}  // namespace dist::detail

// --- on the tape -------------------------------------------------------------------------------

template <class S>
ad::Var<S> mixture_log_prob(const Tanh& dist, ad::Var<S> logits,
                            std::span<const ad::Var<std::type_identity_t<S>>> means,
                            std::span<const ad::Var<std::type_identity_t<S>>> log_stds,
                            ad::Var<S> u) {
  const Index k = logits.cols();
  dist::detail::check_mixture(logits.rows(), k, means.size(), log_stds.size());
  const auto log_w = ad::log_softmax_rows(logits);
  std::vector<ad::Var<S>> terms;
  terms.reserve(static_cast<std::size_t>(k));
  for (Index z = 0; z < k; ++z) {
    const auto zi = static_cast<std::size_t>(z);
    terms.push_back(ad::slice_cols(log_w, z, 1) +
                    dist.gaussian_log_density(means[zi], log_stds[zi], u));
  }
  return ad::logsumexp_rows(ad::concat_cols(terms)) - Tanh::correction(u);
}

/// Packed form: means and log_stds are n x (K d).
template <class S>
ad::Var<S> mixture_log_prob(const Tanh& dist, ad::Var<S> logits, ad::Var<S> means,
                            ad::Var<S> log_stds, ad::Var<S> u) {
  const Index k = logits.cols(), d = u.cols();
  if (means.cols() != k * d || log_stds.cols() != k * d)
    throw Error("mixture_log_prob: packed means and log-stds need K*d = " + std::to_string(k * d) +
                " columns");
  std::vector<ad::Var<S>> mu, ls;
  for (Index z = 0; z < k; ++z) {
    mu.push_back(ad::slice_cols(means, z * d, d));
    ls.push_back(ad::slice_cols(log_stds, z * d, d));
  }
  return mixture_log_prob<S>(dist, logits, mu, ls, u);
}

// --- tape-free ---------------------------------------------------------------------------------

/// log pi(tanh(u)) of row `row`, components given separately (no allocation).
template <class S>
S mixture_log_prob_row(const Tanh& dist, const Matrix<S>& logits,
                       std::span<const Matrix<std::type_identity_t<S>>> means,
                       std::span<const Matrix<std::type_identity_t<S>>> log_stds,
                       const Matrix<S>& u, Index row) {
  const Index k = logits.cols();
  // log-softmax of the logits and logsumexp over components, both with a running maximum.
  const S lmax = logits.row(row).maxCoeff();
  const S log_norm = lmax + math::log(math::exp(logits.row(row).array() - lmax).sum());
  S best = -std::numeric_limits<S>::infinity();
  S acc = 0;  // sum of exp(term - best)
  for (Index z = 0; z < k; ++z) {
    const auto zi = static_cast<std::size_t>(z);
    const S term =
        logits(row, z) - log_norm + dist.gaussian_log_density_row(means[zi], log_stds[zi], u, row);
    if (term > best) {
      acc = acc * math::exp(best - term) + S(1);
      best = term;
    } else {
      acc += math::exp(term - best);
    }
  }
  return best + math::log(acc) - Tanh::correction_row(u, row);
}

template <class S>
Matrix<S> mixture_log_prob(const Tanh& dist, const Matrix<S>& logits,
                           std::span<const Matrix<std::type_identity_t<S>>> means,
                           std::span<const Matrix<std::type_identity_t<S>>> log_stds,
                           const Matrix<S>& u) {
  const Index k = logits.cols();
  dist::detail::check_mixture(logits.rows(), k, means.size(), log_stds.size());
  for (Index z = 0; z < k; ++z) {
    const auto& m = means[static_cast<std::size_t>(z)];
    const auto& s = log_stds[static_cast<std::size_t>(z)];
    if (m.rows() != u.rows() || m.cols() != u.cols() || s.rows() != u.rows() ||
        s.cols() != u.cols() || logits.rows() != u.rows())
      throw Error("mixture_log_prob: component " + std::to_string(z) +
                  " does not match u's shape " + std::to_string(u.rows()) + "x" +
                  std::to_string(u.cols()));
  }
  Matrix<S> out(u.rows(), 1);
  for (Index i = 0; i < u.rows(); ++i)
    out(i, 0) = mixture_log_prob_row<S>(dist, logits, means, log_stds, u, i);
  return out;
}

/// Packed form: means and log_stds are n x (K d).
template <class S>
Matrix<S> mixture_log_prob(const Tanh& dist, const Matrix<S>& logits, const Matrix<S>& means,
                           const Matrix<S>& log_stds, const Matrix<S>& u) {
  const Index k = logits.cols(), d = u.cols();
  if (means.cols() != k * d || log_stds.cols() != k * d)
    throw Error("mixture_log_prob: packed means and log-stds need K*d = " + std::to_string(k * d) +
                " columns");
  std::vector<Matrix<S>> mu, ls;
  for (Index z = 0; z < k; ++z) {
    mu.push_back(means.middleCols(z * d, d));
    ls.push_back(log_stds.middleCols(z * d, d));
  }
  return mixture_log_prob<S>(dist, logits, mu, ls, u);
}

}  // namespace apes
