// Gradient-norm clipping over a whole parameter list (the global L2 norm, as PyTorch's
// clip_grad_norm_ computes it).
#pragma once

#include <cmath>

#include "apes/core/error.hpp"
#include "apes/nn/parameter.hpp"

namespace apes::nn {

/// sqrt(sum over parameters of ||grad||^2), accumulated in double. Eight partial sums, element
/// i of each gradient adding to sum i mod 8, then summed in a fixed order: the order is the
/// source's, so the bits do not depend on the CPU, and the compiler vectorises it (one running
/// sum is a chain of dependent adds, a twentieth of SAC's update on Pendulum).
template <ParameterRange R>
double grad_norm(const R& params) {
  constexpr Index kLanes = 8;
  double part[kLanes] = {};
  for (const auto* p : params) {
    const auto* g = p->grad.data();
    const Index n = p->grad.size();
    Index i = 0;
    for (; i + kLanes <= n; i += kLanes)
      for (Index j = 0; j < kLanes; ++j) {
        const double x = static_cast<double>(g[i + j]);
        part[j] += x * x;
      }
    for (Index j = 0; i < n; ++i, ++j) {
      const double x = static_cast<double>(g[i]);
      part[j] += x * x;
    }
  }
  const double sq =
      ((part[0] + part[4]) + (part[2] + part[6])) + ((part[1] + part[5]) + (part[3] + part[7]));
  return std::sqrt(sq);
}

/// Scales every gradient by max_norm / norm when the global norm exceeds max_norm, and returns
/// the norm before clipping. A non-finite norm is returned with the gradients left untouched, so
/// the caller can see it and skip the step.
template <class R>
requires MutableParameterRange<R>
double clip_grad_norm(R&& params, double max_norm) {
  check(max_norm > 0, "clip_grad_norm: max_norm must be positive");
  using S = parameter_scalar_t<R>;
  const double norm = grad_norm(params);
  if (std::isfinite(norm) && norm > max_norm) {
    const S scale = static_cast<S>(max_norm / norm);
    for (auto* p : params) p->grad *= scale;
  }
  return norm;
}

}  // namespace apes::nn
