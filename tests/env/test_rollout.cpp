#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "apes/env.hpp"

namespace {
using Maze = apes::CorridorMaze<>;
using apes::Real;

// A user environment that never signals the end of an episode itself.
struct Endless {
  static constexpr std::size_t obs_dim = 1;
  static constexpr std::size_t action_dim = 1;
  using Observation = std::array<Real, 1>;
  using Action = std::array<Real, 1>;
  static constexpr Action action_low{0}, action_high{1};
  static constexpr std::array<bool, 1> proprioceptive{true};
  Observation reset(apes::Rng&) { return {0}; }
  apes::StepResult<1> step(const Action& a) { return {{a[0]}, a[0], false, false}; }
  std::size_t horizon() const { return 7; }
};
}  // namespace

TEST_CASE("rollout reports return, length and success and shows every transition") {
  Maze env(Maze::transfer_task("semi-sparse-4"));
  apes::Rng rng(3);
  std::vector<Maze::Observation> seen;
  double rewards = 0;
  const auto r = apes::rollout(
      env, apes::expert_policy(env), rng,
      [&](const Maze::Observation& o, const Maze::Action& a, const apes::StepResult<5>& s) {
        CHECK(a[0] >= 0.0f);
        CHECK(a[0] <= 1.0f);
        seen.push_back(o);
        rewards += s.reward;
      });
  CHECK(r.ret == 8.0);
  CHECK(r.length == 48);
  CHECK(r.success);
  CHECK(r.terminated);
  CHECK_FALSE(r.truncated);
  CHECK(seen.size() == 48);
  CHECK(rewards == 8.0);
  CHECK(seen.front() == Maze::Observation{});
}

TEST_CASE("rollout stops at the horizon when the environment does not truncate") {
  Endless env;
  apes::Rng rng(0);
  const auto r = apes::rollout(
      env, [](const auto&, apes::Rng&) { return Endless::Action{0.5f}; }, rng);
  CHECK(r.length == 7);
  CHECK(r.ret == Approx(3.5));
  CHECK(r.truncated);
  CHECK_FALSE(r.success);
}

TEST_CASE("return statistics use the population standard deviation") {
  apes::ReturnStats st;
  for (double x : {1.0, 2.0, 3.0, 4.0}) {
    apes::RolloutResult r;
    r.ret = x;
    r.length = 10;
    r.success = x > 2;
    st.add(r);
  }
  CHECK(st.episodes() == 4);
  CHECK(st.mean() == Approx(2.5));
  CHECK(st.stddev() == Approx(std::sqrt(1.25)));
  CHECK(st.success_rate() == Approx(0.5));
  CHECK(st.mean_length() == Approx(10.0));
}

TEST_CASE("uniform actions stay inside the action box") {
  apes::Rng rng(1);
  auto pi = apes::uniform_policy<apes::Pendulum>();
  double lo = 1, hi = -1;
  for (int i = 0; i < 10000; ++i) {
    const Real a = pi(apes::Pendulum::Observation{}, rng)[0];
    lo = std::min(lo, double(a));
    hi = std::max(hi, double(a));
  }
  CHECK(lo >= -1.0);
  CHECK(hi <= 1.0);
  CHECK(lo < -0.99);
  CHECK(hi > 0.99);
}

// --- vectorised stepping ---------------------------------------------------------------------
namespace {
// Runs a batch of pendulums with a mix of expert and random actions; returns all observations.
std::vector<Real> run_batch(std::uint64_t seed, std::size_t n) {
  apes::VectorEnv<apes::Pendulum> batch(n, seed);
  batch.reset();
  std::vector<apes::Pendulum::Action> actions(n);
  std::vector<Real> trace;
  auto random = apes::uniform_policy<apes::Pendulum>();
  while (!batch.all_done()) {
    batch.expert_actions(actions);
    for (std::size_t i = 0; i < n; ++i)
      if (batch.rng(i).uniform() < 0.5) actions[i] = random(batch.observation(i), batch.rng(i));
    batch.step(actions);
    for (std::size_t i = 0; i < n; ++i)
      for (Real v : batch.observation(i)) trace.push_back(v);
  }
  return trace;
}
}  // namespace

TEST_CASE("a vector environment with the same seed gives the same trajectories") {
  const auto a = run_batch(42, 4);
  const auto b = run_batch(42, 4);
  const auto c = run_batch(43, 4);
  REQUIRE(a.size() == 200 * 4 * 3);
  CHECK(a == b);
  CHECK(a != c);
}

TEST_CASE("members of a vector environment draw from independent streams Rng(seed, i)") {
  apes::VectorEnv<apes::Pendulum> batch(3, 7);
  batch.reset();
  CHECK(batch.observation(0) != batch.observation(1));
  CHECK(batch.observation(1) != batch.observation(2));
  // Member i starts exactly where a lone pendulum with Rng(seed, i) starts.
  apes::Pendulum lone;
  apes::Rng rng(7, 2);
  CHECK(lone.reset(rng) == batch.observation(2));
}

TEST_CASE("a vector environment keeps finished episodes finished until reset") {
  apes::VectorEnv<Maze> batch(3, 1, Maze(Maze::transfer_task("sparse-2")));
  CHECK(batch.all_done());  // nothing runs before the first reset
  batch.reset();
  batch.env(2).set_task(Maze::source_tasks()[4]);
  batch.reset(2);
  std::vector<Maze::Action> actions(3);
  std::size_t steps = 0;
  while (!batch.all_done()) {
    batch.expert_actions(actions);
    steps += batch.step(actions);
  }
  // The experts finish sparse-2 and the source task in 24 steps, then stop.
  CHECK(steps == 3 * 24);
  for (std::size_t i = 0; i < 3; ++i) {
    CHECK(batch.episode_length(i) == 24);
    CHECK(batch.last(i).terminated);
  }
  CHECK(batch.episode_return(0) == 1.0);
  CHECK(batch.episode_return(2) == 4.0);
  CHECK(batch.step(actions) == 0);
  batch.reset(1);
  CHECK_FALSE(batch.all_done());
  CHECK(batch.step(actions) == 1);
}

TEST_CASE("a vector environment exchanges observations and actions as matrix rows") {
  apes::VectorEnv<Maze> batch(2, 0, Maze(Maze::transfer_task("semi-sparse-4")));
  batch.reset();
  apes::MatrixR act(2, 1);
  act << 0.05f, 0.45f;  // deeper into corridor 0, deeper into corridor 2
  batch.step(act);
  apes::MatrixR obs(2, 5);
  batch.write_observations(obs);
  CHECK(obs(0, 0) == 1.0f);
  CHECK(obs(1, 2) == 1.0f);
  CHECK(obs.sum() == 2.0f);
  apes::MatrixR wrong(3, 1);
  CHECK_THROWS_AS(batch.step(wrong), apes::Error);
  apes::MatrixR wrong_obs(2, 4);
  CHECK_THROWS_AS(batch.write_observations(wrong_obs), apes::Error);
}
