// Gradient-norm clipping over a whole parameter list (the global L2 norm, as PyTorch's
// clip_grad_norm_ computes it).
#pragma once

#include <cmath>

#include "apes/core/error.hpp"
#include "apes/nn/parameter.hpp"

namespace apes::nn {

/// sqrt(sum over parameters of ||grad||^2), accumulated in double.
template <ParameterRange R>
double grad_norm(const R& params) {
  double sq = 0;
  for (const auto* p : params) sq += p->grad.template cast<double>().squaredNorm();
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
