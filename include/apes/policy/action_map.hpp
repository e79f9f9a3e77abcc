// Mapping between a module's squashed output a = tanh(u) in [-1, 1]^d and an environment's action
// box [action_low, action_high] (our statement of the affine map; softlearning rescales the same
// way):  env_a = low + (a + 1) (high - low) / 2.
//
// Behavioural cloning needs the pre-squash target u = atanh(a) of an expert action. An expert
// action on the box's edge would give |u| = infinity, so the target's |a| is first clipped to
// `clip` (< 1; stage 1's `target_action_clip`, default 0.999, |u| <= 3.8).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <span>

#include "apes/core/error.hpp"
#include "apes/core/math.hpp"
#include "apes/core/types.hpp"
#include "apes/env/concepts.hpp"

namespace apes {

template <Environment E>
struct ActionMap {
  using Action = typename E::Action;
  static constexpr std::size_t d = E::action_dim;

  /// The environment action for a squashed output a in [-1, 1]^d.
  template <class S>
  static Action to_env_from_squashed(std::span<const S> a) {
    Action out{};
    for (std::size_t j = 0; j < d; ++j) {
      const double lo = static_cast<double>(E::action_low[j]);
      const double hi = static_cast<double>(E::action_high[j]);
      const double x = std::clamp(static_cast<double>(a[j]), -1.0, 1.0);
      out[j] = static_cast<Real>(lo + (x + 1.0) * 0.5 * (hi - lo));
    }
    return out;
  }
  /// The environment action for a pre-squash u: to_env_from_squashed(tanh(u)).
  template <class S>
  static Action to_env(std::span<const S> u) {
    Action out{};
    for (std::size_t j = 0; j < d; ++j) {
      const double lo = static_cast<double>(E::action_low[j]);
      const double hi = static_cast<double>(E::action_high[j]);
      const double x = math::tanh(static_cast<double>(u[j]));
      out[j] = static_cast<Real>(lo + (x + 1.0) * 0.5 * (hi - lo));
    }
    return out;
  }
  /// The squashed value a in [-1, 1] of environment action dimension j.
  static double squashed(const Action& env_a, std::size_t j) {
    const double lo = static_cast<double>(E::action_low[j]);
    const double hi = static_cast<double>(E::action_high[j]);
    return 2.0 * (static_cast<double>(env_a[j]) - lo) / (hi - lo) - 1.0;
  }
  /// The pre-squash target u = atanh(clip(a)) of an environment action, written into u (d).
  template <class S>
  static void target(const Action& env_a, double clip, std::span<S> u) {
    check(clip > 0 && clip < 1, "ActionMap::target: clip must lie in (0, 1)");
    for (std::size_t j = 0; j < d; ++j)
      u[j] = static_cast<S>(math::atanh(std::clamp(squashed(env_a, j), -clip, clip)));
  }
};

}  // namespace apes
