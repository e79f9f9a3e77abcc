// apes::Pendulum: Gym's Pendulum-v1, for checking algorithms on a dense-reward control task.
//
// Dynamics exactly as gym/gymnasium's pendulum.py (g = 10, m = 1, l = 1, dt = 0.05, max speed
// 8, max torque 2), semi-implicit Euler:
//   thdot' = clip(thdot + (3g/(2l) sin th + 3/(m l^2) u) dt, -8, 8),   th' = th + thdot' dt,
// reward -(angle_normalize(th)^2 + 0.1 thdot^2 + 0.001 u^2) evaluated at the state before the
// step, observation (cos th, sin th, thdot), initial th ~ U[-pi, pi], thdot ~ U[-1, 1], and
// 200-step episodes ended by truncation (Gym's TimeLimit); never terminated. th = 0 is upright.
//
// One deliberate difference: the action is normalised, a in [-1, 1], and the torque is
// u = 2 a (clipped), so every apes environment has a symmetric or unit action box. Gym's raw
// torque u corresponds to a = u / 2; rewards use the torque u, as in Gym.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>

#include "apes/core/error.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/env/concepts.hpp"

namespace apes {

class Pendulum {
 public:
  static constexpr double gravity = 10.0;
  static constexpr double mass = 1.0;
  static constexpr double rod_length = 1.0;
  static constexpr double max_speed = 8.0;
  static constexpr double max_torque = 2.0;
  static constexpr double dt = 0.05;
  static constexpr std::size_t episode_steps = 200;

  // --- the Environment concept --------------------------------------------------------------
  static constexpr std::size_t obs_dim = 3;
  static constexpr std::size_t action_dim = 1;
  using Observation = std::array<Real, obs_dim>;
  using Action = std::array<Real, action_dim>;
  static constexpr Action action_low{-1};
  static constexpr Action action_high{1};
  static constexpr std::array<bool, obs_dim> proprioceptive = all_proprioceptive<obs_dim>();

  Observation reset(Rng& rng) {
    theta_ = rng.uniform(-std::numbers::pi, std::numbers::pi);
    theta_dot_ = rng.uniform(-1.0, 1.0);
    t_ = 0;
    return observation();
  }

  std::size_t horizon() const { return episode_steps; }

  StepResult<obs_dim> step(const Action& action) {
    const double u = torque(action[0]);
    const double th = theta_, thdot = theta_dot_;
    const double th_n = angle_normalize(th);
    const double cost = th_n * th_n + 0.1 * thdot * thdot + 0.001 * u * u;
    double new_thdot = thdot + (3.0 * gravity / (2.0 * rod_length) * std::sin(th) +
                                3.0 / (mass * rod_length * rod_length) * u) *
                                   dt;
    new_thdot = new_thdot < -max_speed ? -max_speed : new_thdot > max_speed ? max_speed : new_thdot;
    theta_ = th + new_thdot * dt;
    theta_dot_ = new_thdot;
    ++t_;
    StepResult<obs_dim> r;
    r.observation = observation();
    r.reward = static_cast<Real>(-cost);
    r.terminated = false;
    r.truncated = t_ >= episode_steps;
    return r;
  }

  /// A scripted swing-up controller, the expert: energy pumping far from the top, a PD
  /// controller near it. Deterministic (the Rng is not used).
  ///
  /// With I = m l^2 / 3 the rod obeys I thdd = (m g l / 2) sin th + u, so the energy
  /// E = I thdot^2 / 2 + (m g l / 2) cos th changes as dE/dt = u thdot; the top has
  /// E* = m g l / 2. Pumping applies full torque along thdot while E < E* (and against it when
  /// E > E*); once the rod is within `catch_angle` of upright a PD law holds it.
  Action expert_action(Rng& /*rng*/) const {
    constexpr double inertia = mass * rod_length * rod_length / 3.0;
    constexpr double top_energy = mass * gravity * rod_length / 2.0;
    constexpr double catch_angle = 0.6;  // rad
    constexpr double kp = 12.0, kd = 2.5;
    const double th = angle_normalize(theta_);
    double u = 0;
    if (std::abs(th) < catch_angle) {
      u = -(kp * th + kd * theta_dot_);
    } else {
      const double energy = 0.5 * inertia * theta_dot_ * theta_dot_ + top_energy * std::cos(theta_);
      const double dir = theta_dot_ >= 0 ? 1.0 : -1.0;
      u = (energy < top_energy ? 1.0 : -1.0) * dir * max_torque;
    }
    u = u < -max_torque ? -max_torque : u > max_torque ? max_torque : u;
    return {static_cast<Real>(u / max_torque)};
  }

  // --- inspection and test hooks ------------------------------------------------------------
  Observation observation() const {
    return {static_cast<Real>(std::cos(theta_)), static_cast<Real>(std::sin(theta_)),
            static_cast<Real>(theta_dot_)};
  }
  double theta() const { return theta_; }
  double theta_dot() const { return theta_dot_; }
  std::size_t time() const { return t_; }
  /// Places the pendulum in a given state (time restarts at 0); for tests and controllers.
  void set_state(double theta, double theta_dot) {
    check(std::isfinite(theta) && std::isfinite(theta_dot),
          "Pendulum::set_state needs finite values");
    theta_ = theta;
    theta_dot_ = theta_dot;
    t_ = 0;
  }

  /// The torque an action applies: u = 2 clip(a, -1, 1); NaN applies none.
  static double torque(Real a) {
    const double x = static_cast<double>(a);
    if (!(x == x)) return 0.0;
    return max_torque * (x < -1 ? -1.0 : x > 1 ? 1.0 : x);
  }

  /// ((x + pi) mod 2 pi) - pi with a non-negative modulo, as Gym's angle_normalize.
  static double angle_normalize(double x) {
    constexpr double two_pi = 2.0 * std::numbers::pi;
    double r = std::fmod(x + std::numbers::pi, two_pi);
    if (r < 0) r += two_pi;
    return r - std::numbers::pi;
  }

 private:
  double theta_ = 0;
  double theta_dot_ = 0;
  std::size_t t_ = 0;
};

static_assert(ExpertEnvironment<Pendulum> && !TaskEnvironment<Pendulum>);

}  // namespace apes
