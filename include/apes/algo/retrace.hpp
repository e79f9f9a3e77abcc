// Retrace(lambda) critic targets over whole episodes (Munos et al. 2016), the critic targets of
// the paper's stage 2 (appendix A.3, "Critic Learning"; as trfl's retrace_ops.py and rlax's
// general_off_policy_returns_from_q_and_v compute them).
//
// A batch holds B episodes as rows and T time steps as columns (T = the longest episode). Row b
// has length[b] valid steps; columns past it are padding. With step t of an episode being
// (x_t, a_t, r_t, x_{t+1}), the target of Q(x_t, a_t) is
//
//   Y_t = r_t + g_t [ V(x_{t+1}) - c_{t+1} Q'(x_{t+1}, a_{t+1}) + c_{t+1} Y_{t+1} ]
//   c_t = lambda * min(1, pi(a_t|x_t) / mu(a_t|x_t)),   g_t = gamma (1 - terminal_t)
//
// (the DESIGN.md form T_{t-1} = r_t + g_t [E_pi Q'(x_t,.) - c_t Q'(x_t,a_t) + c_t T_t] with the
// reward indexed by the step it follows). V(x) = E_pi Q'(x, .) is supplied by the caller (for SAC
// and the KL-regularised objectives it includes the entropy or KL term). The last valid step
// t = L-1 bootstraps one step, Y = r + g V(x_L): with a time-limit truncation g = gamma and
// V(x_L) is the value of the state after the last step; with a termination g = 0. Padded steps
// have c = 0, Y = 0 and mask 0 (excluded from the loss with ad::masked_mean). lambda = 0 gives
// one-step TD targets; lambda = 1 with pi = mu gives the discounted return bootstrapped at the end.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <span>
#include <string>

#include "apes/core/error.hpp"
#include "apes/core/math.hpp"
#include "apes/core/types.hpp"

namespace apes::algo {

/// The inputs of retrace_targets for B episodes of at most T steps (row b is episode b).
template <class S>
struct RetraceInputs {
  Matrix<S> reward;     ///< B x T: r_t
  Matrix<S> q;          ///< B x T: Q'(x_t, a_t) of the target critic
  Matrix<S> value;      ///< B x (T + 1): V(x_t) = E_pi Q'(x_t, .); column length[b] is V(x_L)
  Matrix<S> log_ratio;  ///< B x T: log pi(a_t|x_t) - log mu(a_t|x_t) (mu stored at collection)
  std::span<const Index> length;     ///< valid steps of each episode, 1..T
  std::span<const bool> terminated;  ///< episode b ended in a terminal state (else truncated)
};

/// The validity mask (B x T): 1 on the first length[b] steps of row b, 0 on padding.
template <class S>
void valid_mask(std::span<const Index> length, Index steps, Matrix<S>& mask) {
  mask.setZero(Index(length.size()), steps);
  for (std::size_t b = 0; b < length.size(); ++b) {
    check(length[b] >= 1 && length[b] <= steps, "valid_mask: an episode length is out of range");
    mask.row(Index(b)).head(length[b]).setOnes();
  }
}

/// The truncated importance weights c_t = lambda min(1, exp(log_ratio)) (B x T); 0 on padding.
template <class S>
void retrace_traces(const Matrix<S>& log_ratio, std::span<const Index> length, double lambda,
                    Matrix<S>& c) {
  check(lambda >= 0 && lambda <= 1, "retrace_traces: lambda must lie in [0, 1]");
  c.setZero(log_ratio.rows(), log_ratio.cols());
  for (Index b = 0; b < log_ratio.rows(); ++b)
    for (Index t = 0; t < length[std::size_t(b)]; ++t)
      c(b, t) = static_cast<S>(lambda * std::min(1.0, math::exp(double(log_ratio(b, t)))));
}

/// Retrace(lambda) targets Y (B x T) of Q(x_t, a_t); padded entries are 0. `c` is scratch (the
/// traces, B x T) so that repeated calls allocate nothing.
template <class S>
void retrace_targets(const RetraceInputs<S>& in, double gamma, double lambda, Matrix<S>& out,
                     Matrix<S>& c) {
  const Index B = in.reward.rows(), T = in.reward.cols();
  check(gamma >= 0 && gamma <= 1, "retrace_targets: gamma must lie in [0, 1]");
  if (in.q.rows() != B || in.q.cols() != T || in.log_ratio.rows() != B ||
      in.log_ratio.cols() != T || in.value.rows() != B || in.value.cols() != T + 1)
    throw Error("retrace_targets: reward, q and log_ratio must be B x T and value B x (T + 1)",
                "apes::algo::retrace_targets");
  if (Index(in.length.size()) != B || Index(in.terminated.size()) != B)
    throw Error("retrace_targets: length and terminated need one entry per episode",
                "apes::algo::retrace_targets");
  for (Index b = 0; b < B; ++b)
    check(in.length[std::size_t(b)] >= 1 && in.length[std::size_t(b)] <= T,
          "retrace_targets: an episode length is out of range");
  retrace_traces(in.log_ratio, in.length, lambda, c);
  out.setZero(B, T);
  const S g = static_cast<S>(gamma);
  for (Index b = 0; b < B; ++b) {
    const Index L = in.length[std::size_t(b)];
    const S g_last = in.terminated[std::size_t(b)] ? S(0) : g;
    out(b, L - 1) = in.reward(b, L - 1) + g_last * in.value(b, L);
    for (Index t = L - 2; t >= 0; --t)
      out(b, t) = in.reward(b, t) + g * (in.value(b, t + 1) - c(b, t + 1) * in.q(b, t + 1) +
                                         c(b, t + 1) * out(b, t + 1));
  }
}

template <class S>
Matrix<S> retrace_targets(const RetraceInputs<S>& in, double gamma, double lambda) {
  Matrix<S> out, c;
  retrace_targets(in, gamma, lambda, out, c);
  return out;
}

}  // namespace apes::algo
