// Polyak (exponential moving) averaging of target networks: target <- (1 - tau) target + tau
// online. Used for the target critics of stage 2 (softlearning's tau = 5e-3).
#pragma once

#include <iterator>
#include <ranges>
#include <string>

#include "apes/core/error.hpp"
#include "apes/nn/parameter.hpp"

namespace apes::nn {

/// target <- (1 - tau) target + tau online, parameter by parameter (lists in the same order).
/// tau = 1 copies the online values; tau = 0 leaves the target unchanged.
template <class T, class O>
requires MutableParameterRange<T> && ParameterRange<O> &&
    std::same_as<parameter_scalar_t<T>, parameter_scalar_t<O>>
void polyak_update(T&& target, const O& online, double tau) {
  using S = parameter_scalar_t<T>;
  check(tau >= 0 && tau <= 1, "polyak_update: tau must lie in [0, 1]");
  check(std::ranges::distance(target) == std::ranges::distance(online),
        "polyak_update: the target and online lists differ in length");
  auto o = std::ranges::begin(online);
  for (auto* t : target) {
    const auto* src = *o++;
    if (t->rows() != src->rows() || t->cols() != src->cols())
      throw Error("polyak_update: '" + t->name + "' and '" + src->name + "' differ in shape");
    if (tau == 1) {
      t->value = src->value;
    } else {
      const S a = static_cast<S>(1 - tau), b = static_cast<S>(tau);
      t->value = a * t->value + b * src->value;
    }
  }
}

/// Copies every online value into the target (polyak_update with tau = 1).
template <class T, class O>
requires MutableParameterRange<T> && ParameterRange<O> &&
    std::same_as<parameter_scalar_t<T>, parameter_scalar_t<O>>
void hard_update(T&& target, const O& online) { polyak_update(target, online, 1.0); }

}  // namespace apes::nn
