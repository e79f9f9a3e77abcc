// examples/reach.hpp: Reach, an environment that is not in the toolkit (a point mass on a line
// that must stop on a goal), shared by examples/custom_env.cpp (what an environment is: the
// concepts, rollouts, histories) and examples/own_env_both_stages.cpp (both stages of the paper on
// it). It models the concepts of apes/env/concepts.hpp; no base class, no registration.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <string>
#include <string_view>

#include "apes/core.hpp"
#include "apes/env.hpp"

namespace reach {

using apes::Real;

/// A point mass on [-1, 1] pushed by an acceleration a in [-1, 1]; the task is a goal
/// position. Reward +1 (and the episode terminates) when it rests within 0.05 of the goal.
class Reach {
 public:
  // --- apes::Environment -------------------------------------------------------------------
  // Sizes are compile-time constants, so observations and actions are fixed-size arrays and a
  // step allocates nothing.
  static constexpr std::size_t obs_dim = 3;     // position x, velocity v, goal g
  static constexpr std::size_t action_dim = 1;  // acceleration
  using Observation = std::array<Real, obs_dim>;
  using Action = std::array<Real, action_dim>;
  // The action box. Policies squash their output into it (tanh), random exploration draws in it.
  static constexpr Action action_low{-1};
  static constexpr Action action_high{1};
  // x and v describe the agent itself; the goal is task information (exteroceptive). Modules
  // that are reused on new tasks (the prior, the low level) see only the proprioceptive
  // dimensions: they cannot latch on to a goal they will not see again (appendix D.1).
  static constexpr std::array<bool, obs_dim> proprioceptive{true, true, false};

  static constexpr double dt = 0.1;
  static constexpr std::size_t episode_steps = 50;

  // --- apes::TaskEnvironment ---------------------------------------------------------------
  // A task is any value type. The one-hot k (task_dim entries) is what pi^H and the critic see.
  struct Task {
    std::string_view name;
    double goal = 0;
    std::size_t id = 0;  // position of the one-hot
  };
  static constexpr std::size_t task_dim = 4;

  /// p_source(K): the tasks the expert demonstrates in stage 1.
  static constexpr std::array<Task, 2> source_tasks() {
    return {Task{"left", -0.5, 0}, Task{"right", 0.5, 1}};
  }
  /// p_trans(K): the tasks of stage 2, by name.
  static constexpr std::array<std::string_view, 2> transfer_task_names() {
    return {"far-left", "far-right"};
  }
  static Task transfer_task(std::string_view name) {
    if (name == "far-left") return {"far-left", -0.9, 2};
    if (name == "far-right") return {"far-right", 0.9, 3};
    // Unknown names are an apes::Error that lists the valid ones.
    throw apes::Error(
        "unknown Reach task '" + std::string(name) + "'; valid transfer tasks: far-left, far-right",
        "Reach::transfer_task");
  }
  void set_task(const Task& task) { task_ = task; }
  const Task& task() const { return task_; }
  std::array<Real, task_dim> task_one_hot() const {
    std::array<Real, task_dim> k{};
    k[task_.id] = 1;
    return k;
  }

  // --- the episode -------------------------------------------------------------------------
  /// Starts an episode. Randomness comes only from the caller's Rng (no global state), so runs
  /// are reproducible; an environment that needs noise inside step() can keep a child
  /// generator: noise_ = rng.split().
  Observation reset(apes::Rng& rng) {
    x_ = rng.uniform(-0.1, 0.1);
    v_ = 0;
    t_ = 0;
    success_ = false;
    return observation();
  }

  apes::StepResult<obs_dim> step(const Action& action) {
    const double a = clip(static_cast<double>(action[0]), -1, 1);
    v_ = clip(v_ + 2.0 * a * dt, -1, 1);
    x_ = clip(x_ + v_ * dt, -1, 1);
    ++t_;
    success_ = std::abs(x_ - task_.goal) < 0.05 && std::abs(v_) < 0.1;
    apes::StepResult<obs_dim> r;
    r.observation = observation();
    r.reward = success_ ? 1.0f : 0.0f;
    r.terminated = success_;            // a terminal state: nothing to bootstrap
    r.truncated = t_ >= episode_steps;  // the time limit: bootstrap from here
    return r;
  }

  std::size_t horizon() const { return episode_steps; }

  // --- apes::ExpertEnvironment and apes::HasSuccess ----------------------------------------
  /// A noisy PD controller towards the goal (stage 1 clones it). const: it only reads.
  Action expert_action(apes::Rng& rng) const {
    const double a = 4.0 * (task_.goal - x_) - 3.0 * v_ + rng.uniform(-0.1, 0.1);
    return {static_cast<Real>(clip(a, -1, 1))};
  }
  bool success() const { return success_; }

 private:
  static double clip(double x, double lo, double hi) { return x < lo ? lo : x > hi ? hi : x; }
  Observation observation() const {
    return {static_cast<Real>(x_), static_cast<Real>(v_), static_cast<Real>(task_.goal)};
  }

  Task task_ = source_tasks()[0];
  double x_ = 0, v_ = 0;
  std::size_t t_ = 0;
  bool success_ = false;
};

// The concepts check everything at compile time; a missing member is reported by name
// (e.g. "the required expression 'env.reset(rng)' is invalid").
static_assert(apes::Environment<Reach>);
static_assert(apes::ExpertEnvironment<Reach>);
static_assert(apes::TaskEnvironment<Reach>);
static_assert(apes::HasSuccess<Reach>);
static_assert(apes::proprioceptive_count_v<Reach> == 2);

}  // namespace reach
