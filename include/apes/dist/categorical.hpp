// apes::Categorical<K>: a categorical distribution over K outcomes parameterised by logits.
//
// The paper's high-level policies pi^H and priors pi^H_0 are Categorical<10> over the latent z
// (appendix D: "a categorical latent space of size 10"). Everything is batched: logits are n x K,
// one distribution per row, and per-row results (log_prob, entropy, kl) are n x 1 columns.
// Each function exists on the tape (ad::Var, differentiable) and tape-free (Matrix, for rollouts).
// The exact KL is what the hierarchical KL regulariser uses at the latent level (appendix A.2):
// the latent is marginalised exactly, never sampled through a relaxation.
//
// Logits must be finite (a -inf logit would give 0 * -inf in the entropy and KL).
#pragma once

#include <array>
#include <cmath>
#include <span>
#include <string>
#include <vector>

#include "apes/autodiff.hpp"
#include "apes/core/error.hpp"
#include "apes/core/math.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"

namespace apes {

template <int K>
struct Categorical {
  static_assert(K >= 1, "Categorical<K> needs at least one outcome");
  static constexpr Index size = K;

  // --- on the tape -----------------------------------------------------------------------------

  /// log p, row-wise (n x K).
  template <class S>
  static ad::Var<S> log_probs(ad::Var<S> logits) {
    check_shape(logits.cols());
    return ad::log_softmax_rows(logits);
  }
  /// p, row-wise (n x K).
  template <class S>
  static ad::Var<S> probs(ad::Var<S> logits) {
    check_shape(logits.cols());
    return ad::softmax_rows(logits);
  }
  /// log p(z_i) for each row i (n x 1).
  template <class S>
  static ad::Var<S> log_prob(ad::Var<S> logits, std::span<const Index> z) {
    check_shape(logits.cols());
    check_outcomes(z, logits.rows());
    return ad::gather_rows(ad::log_softmax_rows(logits), z);
  }
  /// H(p) = -sum_k p_k log p_k per row (n x 1), in nats.
  template <class S>
  static ad::Var<S> entropy(ad::Var<S> logits) {
    check_shape(logits.cols());
    const auto logp = ad::log_softmax_rows(logits);
    return -ad::row_sum(ad::exp(logp) * logp);
  }
  /// Exact KL(p || q) = sum_k p_k (log p_k - log q_k) per row (n x 1), in nats.
  template <class S>
  static ad::Var<S> kl(ad::Var<S> logits_p, ad::Var<S> logits_q) {
    check_shape(logits_p.cols());
    check_shape(logits_q.cols());
    check(logits_p.rows() == logits_q.rows(), "Categorical::kl: p and q differ in batch size");
    const auto logp = ad::log_softmax_rows(logits_p);
    const auto logq = ad::log_softmax_rows(logits_q);
    return ad::row_sum(ad::exp(logp) * (logp - logq));
  }

  // --- tape-free --------------------------------------------------------------------------------

  template <class S>
  static Matrix<S> log_probs(const Matrix<S>& logits) {
    check_shape(logits.cols());
    return ad::eval::log_softmax_rows(logits);
  }
  template <class S>
  static Matrix<S> probs(const Matrix<S>& logits) {
    check_shape(logits.cols());
    return ad::eval::softmax_rows(logits);
  }
  template <class S>
  static Matrix<S> log_prob(const Matrix<S>& logits, std::span<const Index> z) {
    check_shape(logits.cols());
    check_outcomes(z, logits.rows());
    Matrix<S> out(logits.rows(), 1);
    for (Index i = 0; i < logits.rows(); ++i) {
      const S m = logits.row(i).maxCoeff();
      const S lse = m + math::log(math::exp(logits.row(i).array() - m).sum());
      out(i, 0) = logits(i, z[static_cast<std::size_t>(i)]) - lse;
    }
    return out;
  }
  template <class S>
  static Matrix<S> entropy(const Matrix<S>& logits) {
    const Matrix<S> logp = log_probs(logits);
    return -(math::exp(logp.array()) * logp.array()).rowwise().sum().matrix();
  }
  template <class S>
  static Matrix<S> kl(const Matrix<S>& logits_p, const Matrix<S>& logits_q) {
    check(logits_p.rows() == logits_q.rows(), "Categorical::kl: p and q differ in batch size");
    const Matrix<S> logp = log_probs(logits_p);
    const Matrix<S> logq = log_probs(logits_q);
    return (math::exp(logp.array()) * (logp - logq).array()).rowwise().sum().matrix();
  }

  /// Draws z ~ p for one row of logits (no allocation).
  template <class Derived>
  static Index sample(const Eigen::MatrixBase<Derived>& logits, Index row, Rng& rng) {
    check_shape(logits.cols());
    check(row >= 0 && row < logits.rows(), "Categorical::sample: row out of range");
    std::array<double, K> w{};
    const double m = static_cast<double>(logits.row(row).maxCoeff());
    for (int k = 0; k < K; ++k) w[k] = math::exp(static_cast<double>(logits(row, k)) - m);
    return static_cast<Index>(rng.categorical(std::span<const double>(w)));
  }
  /// Draws one z per row.
  template <class Derived>
  static std::vector<Index> sample(const Eigen::MatrixBase<Derived>& logits, Rng& rng) {
    std::vector<Index> z(static_cast<std::size_t>(logits.rows()));
    for (Index i = 0; i < logits.rows(); ++i)
      z[static_cast<std::size_t>(i)] = sample(logits, i, rng);
    return z;
  }
  /// The most likely outcome of one row (deterministic evaluation).
  template <class Derived>
  static Index mode(const Eigen::MatrixBase<Derived>& logits, Index row) {
    check_shape(logits.cols());
    Index best = 0;
    logits.row(row).maxCoeff(&best);
    return best;
  }

 private:
  static void check_shape(Index cols) {
    if (cols != K)
      throw Error("Categorical<" + std::to_string(K) + ">: logits have " + std::to_string(cols) +
                  " columns");
  }
  static void check_outcomes(std::span<const Index> z, Index rows) {
    check(static_cast<Index>(z.size()) == rows,
          "Categorical::log_prob: one outcome per row is needed");
    for (Index k : z) check(k >= 0 && k < K, "Categorical::log_prob: outcome out of range");
  }
};

}  // namespace apes
