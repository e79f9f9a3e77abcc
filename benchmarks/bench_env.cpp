// Environment throughput: CorridorMaze steps (expert and uniform random actions), Pendulum
// steps, history tiling per step and per episode, and a vector of environments.
// Items per second = environment steps (or tiled history rows) per second, on one core.
//
//   cmake --build build --target bench_env && ./build/benchmarks/bench_env
#include <benchmark/benchmark.h>

#include <array>
#include <vector>

#include "apes/env.hpp"

namespace {

using Maze = apes::CorridorMaze<>;

// Steps with the expert's actions (the expert samples inside the optimal bin).
void BM_CorridorMazeExpert(benchmark::State& state) {
  Maze env(Maze::transfer_task("semi-sparse-4"));
  apes::Rng rng(1);
  env.reset(rng);
  double ret = 0;
  for (auto _ : state) {
    const auto s = env.step(env.expert_action(rng));
    ret += s.reward;
    if (s.done()) env.reset(rng);
    benchmark::DoNotOptimize(s);
  }
  benchmark::DoNotOptimize(ret);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_CorridorMazeExpert);

// Steps with uniform random actions in [0, 1].
void BM_CorridorMazeRandom(benchmark::State& state) {
  Maze env(Maze::transfer_task("semi-sparse-4"));
  apes::Rng rng(2);
  env.reset(rng);
  for (auto _ : state) {
    const Maze::Action a{static_cast<apes::Real>(rng.uniform())};
    const auto s = env.step(a);
    if (s.done()) env.reset(rng);
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_CorridorMazeRandom);

// The step alone: uniform random actions drawn in advance, so no random numbers are generated
// in the loop. 2^20 of them: the branch predictor learns a short repeating sequence (with 4096
// actions the step looked 25% cheaper than it is).
void BM_CorridorMazeStepOnly(benchmark::State& state) {
  Maze env(Maze::transfer_task("semi-sparse-4"));
  apes::Rng rng(3);
  constexpr std::size_t n = std::size_t{1} << 20;
  std::vector<Maze::Action> actions(n);
  for (auto& a : actions) a = {static_cast<apes::Real>(rng.uniform())};
  env.reset(rng);
  std::size_t i = 0;
  for (auto _ : state) {
    const auto s = env.step(actions[i]);
    i = (i + 1) & (n - 1);
    if (s.done()) env.reset(rng);
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_CorridorMazeStepOnly);

void BM_PendulumRandom(benchmark::State& state) {
  apes::Pendulum env;
  apes::Rng rng(4);
  env.reset(rng);
  for (auto _ : state) {
    const apes::Pendulum::Action a{static_cast<apes::Real>(rng.uniform(-1, 1))};
    const auto s = env.step(a);
    if (s.done()) env.reset(rng);
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PendulumRandom);

void BM_PendulumExpert(benchmark::State& state) {
  apes::Pendulum env;
  apes::Rng rng(5);
  env.reset(rng);
  for (auto _ : state) {
    const auto s = env.step(env.expert_action(rng));
    if (s.done()) env.reset(rng);
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PendulumExpert);

// Per step of a rollout: push (a_{t-1}, s_t) into the history and write the with-task view
// (the input of pi^H) into a buffer. Includes the CorridorMaze step with random actions.
template <std::size_t N>
void BM_HistoryPerStep(benchmark::State& state) {
  using H = apes::History<Maze, N>;
  Maze env(Maze::transfer_task("semi-sparse-4"));
  apes::Rng rng(6);
  H h(env.reset(rng));
  const auto k = env.task_one_hot();
  std::array<apes::Real, H::template size<apes::HistoryView::with_task>> x{};
  for (auto _ : state) {
    const Maze::Action a{static_cast<apes::Real>(rng.uniform())};
    const auto s = env.step(a);
    if (s.done()) {
      h.reset(env.reset(rng));
    } else {
      h.push(a, s.observation);
    }
    h.template write<apes::HistoryView::with_task>(x, k);
    benchmark::DoNotOptimize(x.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_HistoryPerStep<1>)->Name("BM_HistoryPerStep/H1");
BENCHMARK(BM_HistoryPerStep<10>)->Name("BM_HistoryPerStep/H10");
BENCHMARK(BM_HistoryPerStep<20>)->Name("BM_HistoryPerStep/H20");

// Batch assembly: the H20 proprioceptive history of every step of a 60-step episode written
// into rows of a preallocated matrix. Items = rows.
void BM_HistoryWriteEpisodeH20(benchmark::State& state) {
  using H = apes::History<Maze, 20>;
  Maze env(Maze::transfer_task("semi-sparse-4"));
  apes::Rng rng(7);
  std::vector<Maze::Observation> obs{env.reset(rng)};
  std::vector<Maze::Action> acts;
  for (int t = 0; t < 60; ++t) {
    const Maze::Action a{static_cast<apes::Real>(rng.uniform())};
    acts.push_back(a);
    obs.push_back(env.step(a).observation);
  }
  apes::MatrixR m(static_cast<apes::Index>(obs.size()), H::size<apes::HistoryView::proprioceptive>);
  for (auto _ : state) {
    H::write_episode<apes::HistoryView::proprioceptive>(obs, acts, m, 0);
    benchmark::DoNotOptimize(m.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(obs.size()));
}
BENCHMARK(BM_HistoryWriteEpisodeH20);

// 128 CorridorMazes stepped together with their experts until every episode ends, then reset.
void BM_VectorCorridorMazeExpert(benchmark::State& state) {
  apes::VectorEnv<Maze> batch(128, 8, Maze(Maze::transfer_task("semi-sparse-4")));
  std::vector<Maze::Action> actions(batch.size());
  batch.reset();
  std::int64_t steps = 0;
  for (auto _ : state) {
    batch.expert_actions(actions);
    steps += static_cast<std::int64_t>(batch.step(actions));
    if (batch.all_done()) batch.reset();
  }
  state.SetItemsProcessed(steps);
}
BENCHMARK(BM_VectorCorridorMazeExpert);

}  // namespace

BENCHMARK_MAIN();
