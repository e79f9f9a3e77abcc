// The environment concepts: what a type must provide to be used by every apes algorithm.
//
// A model of apes::Environment is a plain value type (no base class, no virtual functions):
//
//   struct MyEnv {
//     static constexpr std::size_t obs_dim = 3;     // observation size, known at compile time
//     static constexpr std::size_t action_dim = 1;  // action size, known at compile time
//     using Observation = std::array<apes::Real, obs_dim>;
//     using Action = std::array<apes::Real, action_dim>;
//     static constexpr Action action_low{-1}, action_high{1};  // the action box
//     static constexpr std::array<bool, obs_dim> proprioceptive{true, true, false};
//     Observation reset(apes::Rng& rng);                     // start an episode
//     apes::StepResult<obs_dim> step(const Action& a);       // advance one step
//     std::size_t horizon() const;                           // the step limit (truncation)
//   };
//
// Observations and actions are std::array<Real, N> so that a step allocates nothing and an
// environment can be constexpr (CorridorMaze runs inside static_assert).
//
// `proprioceptive` marks the agent-centric observation dimensions: modules that are reused
// across tasks (the prior, the low level) see only those, never the task id nor exteroceptive
// dimensions (appendix D.1: "any reused modules are not given access to task-dependent
// information, namely task-id (k) and exteroceptive information").
//
// Refinements: ExpertEnvironment (a scripted expert, used by stage 1), TaskEnvironment (a
// task one-hot, the source task set and named transfer tasks) and HasSuccess (a success test).
// examples/custom_env.cpp is a complete, commented model of all of them.
#pragma once

#include <array>
#include <concepts>
#include <cstddef>
#include <ranges>
#include <string_view>
#include <type_traits>

#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"

namespace apes {

/// What step() returns. `terminated` and `truncated` have Gymnasium's meaning: terminated is a
/// terminal state of the task's MDP (do not bootstrap from it); truncated is the time limit
/// (the state is not terminal, bootstrap). Both may be true on the same step; terminated wins.
template <std::size_t ObsDim>
struct StepResult {
  std::array<Real, ObsDim> observation{};
  Real reward = 0;
  bool terminated = false;
  bool truncated = false;

  constexpr bool done() const { return terminated || truncated; }
  constexpr bool operator==(const StepResult&) const = default;
};

namespace detail {
// Names a type only when V is a constant expression (so a concept can ask for constexpr data).
template <auto V>
struct constant {};
}  // namespace detail

/// An episodic environment with compile-time observation and action sizes.
template <class E>
concept Environment =
    // sizes: static constexpr, positive
    requires {
  typename std::integral_constant<std::size_t, E::obs_dim>;
  typename std::integral_constant<std::size_t, E::action_dim>;
}
&&(E::obs_dim > 0) && (E::action_dim > 0) &&
    // value types: fixed-size arrays of Real
    std::same_as<typename E::Observation, std::array<Real, E::obs_dim>>&& std::same_as<
        typename E::Action, std::array<Real, E::action_dim>>&&
    // the action box, as constants
    std::same_as<std::remove_cv_t<decltype(E::action_low)>, typename E::Action>&& std::same_as<
        std::remove_cv_t<decltype(E::action_high)>, typename E::Action>&& requires {
  typename detail::constant<E::action_low>;
  typename detail::constant<E::action_high>;
}
&&
    // which observation dimensions are proprioceptive (appendix D.1), as a constant mask
    std::same_as<std::remove_cv_t<decltype(E::proprioceptive)>,
                 std::array<bool, E::obs_dim>>&& requires {
  typename detail::constant<E::proprioceptive>;
}
&&
    // the episode interface
    requires(E& env, const E& cenv, Rng& rng, const typename E::Action& action) {
  { env.reset(rng) } -> std::same_as<typename E::Observation>;
  { env.step(action) } -> std::same_as<StepResult<E::obs_dim>>;
  { cenv.horizon() } -> std::convertible_to<std::size_t>;
};

/// An environment with a scripted expert (stage 1 clones it): expert_action reads the current
/// state (and the task) and draws the expert's action with the caller's Rng.
template <class E>
concept ExpertEnvironment = Environment<E> && requires(const E& cenv, Rng& rng) {
  { cenv.expert_action(rng) } -> std::same_as<typename E::Action>;
};

/// An environment conditioned on a task k: a one-hot of static size task_dim, the source task
/// set p_source(K) (stage 1) and named transfer tasks p_trans(K) (stage 2); each Task has an
/// `id`, its position in the one-hot. transfer_task(name)
/// throws apes::Error listing the valid names when `name` is unknown.
template <class E>
concept TaskEnvironment = Environment<E> && requires {
  typename E::Task;
} && requires {
  typename std::integral_constant<std::size_t, E::task_dim>;
} &&(E::task_dim > 0) &&
    requires(E& env, const E& cenv, const typename E::Task& task, std::string_view name) {
  { cenv.task_one_hot() } -> std::same_as<std::array<Real, E::task_dim>>;
  { cenv.task() } -> std::convertible_to<typename E::Task>;
  env.set_task(task);
  { E::source_tasks() } -> std::ranges::random_access_range;
  { E::source_tasks()[0] } -> std::convertible_to<typename E::Task>;
  { E::transfer_task_names() } -> std::ranges::random_access_range;
  { E::transfer_task_names()[0] } -> std::convertible_to<std::string_view>;
  { E::transfer_task(name) } -> std::same_as<typename E::Task>;
} && requires(const typename E::Task& task) {
  // the task's position in the one-hot (the trainers record it with each stored episode)
  { task.id } -> std::convertible_to<std::size_t>;
};

/// An environment that can say whether the episode so far solved its task.
template <class E>
concept HasSuccess = requires(const E& cenv) {
  { cenv.success() } -> std::convertible_to<bool>;
};

// --- traits that algorithms use, so that they work with any model of the concepts -------------

/// Size of the task features: E::task_dim for a TaskEnvironment, 0 otherwise.
template <class E>
inline constexpr std::size_t task_dim_v = [] {
  if constexpr (TaskEnvironment<E>) {
    return E::task_dim;
  } else {
    return std::size_t{0};
  }
}();

/// The task features of `env` (its one-hot), or an empty array for a task-free environment.
template <Environment E>
constexpr std::array<Real, task_dim_v<E>> task_features(const E& env) {
  if constexpr (TaskEnvironment<E>) {
    return env.task_one_hot();
  } else {
    return {};
  }
}

/// Whether the episode so far succeeded; false for an environment without a success test.
template <Environment E>
constexpr bool success_of(const E& env) {
  if constexpr (HasSuccess<E>) {
    return static_cast<bool>(env.success());
  } else {
    return false;
  }
}

/// Number of proprioceptive observation dimensions.
template <Environment E>
inline constexpr std::size_t proprioceptive_count_v = [] {
  std::size_t n = 0;
  for (bool p : E::proprioceptive) n += p ? 1 : 0;
  return n;
}();

/// The indices of the proprioceptive observation dimensions, in increasing order.
template <Environment E>
constexpr std::array<std::size_t, proprioceptive_count_v<E>> proprioceptive_indices() {
  std::array<std::size_t, proprioceptive_count_v<E>> idx{};
  std::size_t n = 0;
  for (std::size_t i = 0; i < E::obs_dim; ++i)
    if (E::proprioceptive[i]) idx[n++] = i;
  return idx;
}

/// A mask with every dimension proprioceptive (for environments without exteroceptive parts).
template <std::size_t N>
constexpr std::array<bool, N> all_proprioceptive() {
  std::array<bool, N> m{};
  for (auto& b : m) b = true;
  return m;
}

}  // namespace apes
