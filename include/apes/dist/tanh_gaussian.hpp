// apes::Tanh: the tanh-squashed diagonal Gaussian of SAC (softlearning), used by the paper's
// low-level policies pi^L and pi^L_0 (appendix D: outputs squashed by tanh to the action range).
//
//   u = mu + sigma * eps,  eps ~ N(0, I),  a = tanh(u),   sigma = exp(clip(log_std))
//   log pi(a) = sum_j [ log N(u_j; mu_j, sigma_j) - log|d tanh(u_j)/du_j| ]
//   log|d tanh(u)/du| = log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u))   (stable form)
//
// Every function that takes a log-std clips it to [log_std_min, log_std_max] first (gradient zero
// outside, as tf.clip_by_value). The defaults are softlearning's [-20, 2]; stage 1 may lower the
// cap (log sigma <= -3 stopped mode averaging in the low level, see DESIGN.md).
// Batched: mean, log_std, u and a are n x d; log_prob is n x 1.
// Log-densities are taken at the pre-squash u, never at atanh(a) of a rounded action; unsquash()
// exists for actions whose u was not kept.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "apes/autodiff.hpp"
#include "apes/core/error.hpp"
#include "apes/core/math.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"

namespace apes {

template <class T>
struct TanhSample {
  T u;  ///< pre-squash Gaussian sample
  T a;  ///< the action tanh(u)
};

namespace dist::detail {
template <class S>
S log_dtanh(S u) {  // log(1 - tanh(u)^2), stable
  return S(2) * (std::numbers::ln2_v<S> - u - math::softplus(S(-2) * u));
}
}  // namespace dist::detail

struct Tanh {
  double log_std_min = -20;
  double log_std_max = 2;

  void validate() const {
    check(log_std_min < log_std_max, "Tanh: log_std_min must be below log_std_max");
  }

  // --- on the tape -----------------------------------------------------------------------------

  template <class S>
  ad::Var<S> clip_log_std(ad::Var<S> log_std) const {
    return ad::clamp(log_std, static_cast<S>(log_std_min), static_cast<S>(log_std_max));
  }

  /// Reparameterised sample with the given standard-normal noise (n x d).
  template <class S>
  TanhSample<ad::Var<S>> sample(ad::Var<S> mean, ad::Var<S> log_std, const Matrix<S>& eps) const {
    check_same(mean.rows(), mean.cols(), log_std.rows(), log_std.cols(), "log_std");
    check_same(mean.rows(), mean.cols(), eps.rows(), eps.cols(), "eps");
    const auto u = mean + ad::exp(clip_log_std(log_std)) * mean.tape().constant(eps);
    return {u, ad::tanh(u)};
  }
  /// Reparameterised sample, noise drawn from `rng`.
  template <class S>
  TanhSample<ad::Var<S>> sample(ad::Var<S> mean, ad::Var<S> log_std, Rng& rng) const {
    Matrix<S> eps(mean.rows(), mean.cols());
    fill_normal(eps, rng);
    return sample(mean, log_std, eps);
  }

  /// log pi(tanh(u)) per row (n x 1).
  template <class S>
  ad::Var<S> log_prob(ad::Var<S> mean, ad::Var<S> log_std, ad::Var<S> u) const {
    return gaussian_log_density(mean, log_std, u) - correction(u);
  }
  /// log pi(tanh(u)) per row for a given (not differentiated) u.
  template <class S>
  ad::Var<S> log_prob(ad::Var<S> mean, ad::Var<S> log_std, const Matrix<S>& u) const {
    return log_prob(mean, log_std, mean.tape().constant(u));
  }

  /// sum_j log N(u_j; mu_j, sigma_j) per row (n x 1): the density of u before squashing.
  template <class S>
  ad::Var<S> gaussian_log_density(ad::Var<S> mean, ad::Var<S> log_std, ad::Var<S> u) const {
    check_same(mean.rows(), mean.cols(), log_std.rows(), log_std.cols(), "log_std");
    check_same(mean.rows(), mean.cols(), u.rows(), u.cols(), "u");
    const auto ls = clip_log_std(log_std);
    const auto z = (u - mean) * ad::exp(-ls);
    return ad::row_sum(ad::square(z) * S(-0.5) - ls) -
           static_cast<S>(u.cols()) * math::half_log_2pi<S>;
  }

  /// sum_j log|d tanh(u_j)/du_j| per row (n x 1), in the stable form 2 (log 2 - u - softplus(-2u)).
  template <class S>
  static ad::Var<S> correction(ad::Var<S> u) {
    return ad::row_sum(u + ad::softplus(u * S(-2))) * S(-2) +
           static_cast<S>(2 * std::numbers::ln2 * static_cast<double>(u.cols()));
  }

  /// The deterministic action tanh(mu) (evaluation, as softlearning).
  template <class S>
  static ad::Var<S> mode(ad::Var<S> mean) {
    return ad::tanh(mean);
  }

  // --- tape-free --------------------------------------------------------------------------------

  template <class S>
  S clip_log_std(S log_std) const {
    return std::clamp(log_std, static_cast<S>(log_std_min), static_cast<S>(log_std_max));
  }
  template <class S>
  Matrix<S> clip_log_std(const Matrix<S>& log_std) const {
    return log_std.cwiseMax(static_cast<S>(log_std_min)).cwiseMin(static_cast<S>(log_std_max));
  }

  /// Sample into u and a (resized to n x d; no allocation when their size is unchanged).
  template <class S>
  void sample(const Matrix<S>& mean, const Matrix<S>& log_std, Rng& rng, Matrix<S>& u,
              Matrix<S>& a) const {
    check_same(mean.rows(), mean.cols(), log_std.rows(), log_std.cols(), "log_std");
    u.resize(mean.rows(), mean.cols());
    a.resize(mean.rows(), mean.cols());
    for (Index i = 0; i < mean.size(); ++i) {
      const S sigma = math::exp(clip_log_std(log_std.data()[i]));
      u.data()[i] = mean.data()[i] + sigma * static_cast<S>(rng.normal());
      a.data()[i] = math::tanh(u.data()[i]);
    }
  }
  template <class S>
  TanhSample<Matrix<S>> sample(const Matrix<S>& mean, const Matrix<S>& log_std, Rng& rng) const {
    TanhSample<Matrix<S>> s;
    sample(mean, log_std, rng, s.u, s.a);
    return s;
  }

  /// log pi(tanh(u)) of one row (no allocation).
  template <class S>
  S log_prob_row(const Matrix<S>& mean, const Matrix<S>& log_std, const Matrix<S>& u,
                 Index row) const {
    return gaussian_log_density_row(mean, log_std, u, row) - correction_row(u, row);
  }
  /// log pi(tanh(u)) per row (n x 1).
  template <class S>
  Matrix<S> log_prob(const Matrix<S>& mean, const Matrix<S>& log_std, const Matrix<S>& u) const {
    check_same(mean.rows(), mean.cols(), log_std.rows(), log_std.cols(), "log_std");
    check_same(mean.rows(), mean.cols(), u.rows(), u.cols(), "u");
    Matrix<S> out(mean.rows(), 1);
    for (Index i = 0; i < mean.rows(); ++i) out(i, 0) = log_prob_row(mean, log_std, u, i);
    return out;
  }

  template <class S>
  S gaussian_log_density_row(const Matrix<S>& mean, const Matrix<S>& log_std, const Matrix<S>& u,
                             Index row) const {
    S sum = 0;
    for (Index j = 0; j < mean.cols(); ++j) {
      const S ls = clip_log_std(log_std(row, j));
      const S z = (u(row, j) - mean(row, j)) * math::exp(-ls);
      sum += S(-0.5) * z * z - ls - math::half_log_2pi<S>;
    }
    return sum;
  }
  template <class S>
  static S correction_row(const Matrix<S>& u, Index row) {
    S sum = 0;
    for (Index j = 0; j < u.cols(); ++j) sum += dist::detail::log_dtanh(u(row, j));
    return sum;
  }
  template <class S>
  static Matrix<S> correction(const Matrix<S>& u) {
    Matrix<S> out(u.rows(), 1);
    for (Index i = 0; i < u.rows(); ++i) out(i, 0) = correction_row(u, i);
    return out;
  }

  template <class S>
  static Matrix<S> mode(const Matrix<S>& mean) {
    return math::tanh(mean.array()).matrix();
  }

  /// u = atanh(a), with |a| first clamped to 1 - 4 eps(S) so that a rounded +-1 stays finite.
  template <class S>
  static Matrix<S> unsquash(const Matrix<S>& a) {
    const S lim = S(1) - S(4) * std::numeric_limits<S>::epsilon();
    return a.cwiseMax(-lim).cwiseMin(lim).array().atanh().matrix();
  }

 private:
  template <class S>
  static void fill_normal(Matrix<S>& eps, Rng& rng) {
    for (Index i = 0; i < eps.size(); ++i) eps.data()[i] = static_cast<S>(rng.normal());
  }
  static void check_same(Index r, Index c, Index r2, Index c2, const char* what) {
    if (r != r2 || c != c2)
      throw Error(std::string("Tanh: ") + what + " is " + std::to_string(r2) + "x" +
                  std::to_string(c2) + " but the mean is " + std::to_string(r) + "x" +
                  std::to_string(c));
  }
};

}  // namespace apes
