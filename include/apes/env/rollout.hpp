// Generic episode helpers for any apes::Environment: run one episode with a policy, collect
// return statistics over many. constexpr, so CorridorMaze episodes can run in static_assert.
//
// A policy is any callable policy(const Observation&, Rng&) -> Action. A policy that needs more
// than the current observation (a history, the task) keeps its own state or captures the
// environment: expert_policy(env) is [&env](auto const&, Rng& r) { return env.expert_action(r); }.
#pragma once

#include <cmath>
#include <concepts>
#include <cstddef>
#include <utility>

#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/env/concepts.hpp"

namespace apes {

/// The outcome of one episode.
struct RolloutResult {
  double ret = 0;           // undiscounted return
  std::size_t length = 0;   // steps taken
  bool success = false;     // success_of(env) at the end (false if the env has no success test)
  bool terminated = false;  // ended in a terminal state
  bool truncated = false;   // ended by the time limit (or the horizon)
};

/// A policy callable for environment E.
template <class P, class E>
concept PolicyFor = Environment<E> && std::invocable<P&, const typename E::Observation&, Rng&> &&
                    std::same_as < std::invoke_result_t<P&, const typename E::Observation&, Rng&>,
typename E::Action > ;

/// Does nothing with a step (the default observer of rollout).
struct IgnoreStep {
  template <class... T>
  constexpr void operator()(const T&...) const {}
};

/// Runs one episode: reset, then step with `policy` until terminated, truncated or horizon()
/// steps. `on_step(observation, action, step_result)` sees every transition (for recording).
template <Environment E, PolicyFor<E> Policy, class OnStep = IgnoreStep>
constexpr RolloutResult rollout(E& env, Policy&& policy, Rng& rng, OnStep&& on_step = {}) {
  RolloutResult r;
  typename E::Observation obs = env.reset(rng);
  const std::size_t horizon = static_cast<std::size_t>(env.horizon());
  while (r.length < horizon) {
    const typename E::Action action = policy(std::as_const(obs), rng);
    const StepResult<E::obs_dim> s = env.step(action);
    on_step(std::as_const(obs), action, s);
    r.ret += static_cast<double>(s.reward);
    ++r.length;
    obs = s.observation;
    if (s.done()) {
      r.terminated = s.terminated;
      r.truncated = s.truncated;
      break;
    }
  }
  if (!r.terminated && !r.truncated) r.truncated = true;  // stopped at horizon()
  r.success = success_of(env);
  return r;
}

/// The environment's scripted expert as a policy (the environment must outlive it).
template <ExpertEnvironment E>
constexpr auto expert_policy(const E& env) {
  return [&env](const typename E::Observation&, Rng& rng) { return env.expert_action(rng); };
}

/// Uniform random actions inside E's action box.
template <Environment E>
constexpr auto uniform_policy() {
  return [](const typename E::Observation&, Rng& rng) {
    typename E::Action a{};
    for (std::size_t i = 0; i < E::action_dim; ++i)
      a[i] = static_cast<Real>(rng.uniform(static_cast<double>(E::action_low[i]),
                                           static_cast<double>(E::action_high[i])));
    return a;
  };
}

/// Running return statistics (Welford): mean, population standard deviation, success rate.
class ReturnStats {
 public:
  constexpr void add(const RolloutResult& r) {
    ++episodes_;
    const double d = r.ret - mean_;
    mean_ += d / static_cast<double>(episodes_);
    m2_ += d * (r.ret - mean_);
    length_sum_ += static_cast<double>(r.length);
    successes_ += r.success ? 1 : 0;
  }
  constexpr std::size_t episodes() const { return episodes_; }
  constexpr double mean() const { return mean_; }
  /// Population standard deviation (numpy's default, ddof = 0).
  double stddev() const {
    return episodes_ == 0 ? 0.0 : std::sqrt(m2_ / static_cast<double>(episodes_));
  }
  constexpr double variance() const {
    return episodes_ == 0 ? 0.0 : m2_ / static_cast<double>(episodes_);
  }
  constexpr double mean_length() const {
    return episodes_ == 0 ? 0.0 : length_sum_ / static_cast<double>(episodes_);
  }
  constexpr double success_rate() const {
    return episodes_ == 0 ? 0.0 : static_cast<double>(successes_) / static_cast<double>(episodes_);
  }

 private:
  std::size_t episodes_ = 0;
  std::size_t successes_ = 0;
  double mean_ = 0;
  double m2_ = 0;
  double length_sum_ = 0;
};

/// Runs `episodes` episodes of `policy` and returns their statistics.
template <Environment E, PolicyFor<E> Policy>
constexpr ReturnStats evaluate(E& env, Policy&& policy, Rng& rng, std::size_t episodes) {
  ReturnStats stats;
  for (std::size_t i = 0; i < episodes; ++i) stats.add(rollout(env, policy, rng));
  return stats;
}

}  // namespace apes
