// Stack throughput: env steps per second of the Bullet Stack domain driven by its scripted expert
// (noise std 0.07), on one core. Items per second = env steps per second; one step is 15 physics
// substeps of 8 ms plus one damped-least-squares IK solve. Episodes reset when they end, and a
// reset rebuilds the Bullet world (included in the time, as in training).
//
//   cmake --build build --target bench_stack && ./build/benchmarks/bench_stack
#include <benchmark/benchmark.h>

#include "apes/stack.hpp"

namespace {

using apes::stack::Stack;

// Expert action + step on one task, resets included.
void run_expert(benchmark::State& state, const Stack::Task& task) {
  Stack env(task);
  apes::Rng rng(7);
  env.reset(rng);
  double ret = 0;
  std::size_t episodes = 0;
  for (auto _ : state) {
    const auto s = env.step(env.expert_action(rng));
    ret += s.reward;
    if (s.done()) {
      env.reset(rng);
      ++episodes;
    }
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["return_per_episode"] = episodes > 0 ? ret / static_cast<double>(episodes) : 0.0;
}

void BM_StackExpertBlocks4(benchmark::State& state) {
  run_expert(state, Stack::transfer_task("blocks-4"));
}
BENCHMARK(BM_StackExpertBlocks4)->Unit(benchmark::kMicrosecond)->MinTime(3.0);

void BM_StackExpertSource01(benchmark::State& state) {
  run_expert(state, Stack::source_tasks()[0]);
}
BENCHMARK(BM_StackExpertSource01)->Unit(benchmark::kMicrosecond)->MinTime(3.0);

// The step alone with a fixed action (hold still, gripper open): physics and IK without the
// expert's bookkeeping; reset every 65 steps.
void BM_StackStepHold(benchmark::State& state) {
  Stack env(Stack::transfer_task("blocks-4"));
  apes::Rng rng(8);
  env.reset(rng);
  const Stack::Action hold{0, 0, 0, 1};
  for (auto _ : state) {
    const auto s = env.step(hold);
    if (s.done()) env.reset(rng);
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_StackStepHold)->Unit(benchmark::kMicrosecond)->MinTime(3.0);

// Building a fresh Bullet world (what every reset does).
void BM_StackReset(benchmark::State& state) {
  Stack env(Stack::transfer_task("blocks-4"));
  apes::Rng rng(9);
  for (auto _ : state) benchmark::DoNotOptimize(env.reset(rng));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_StackReset)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
