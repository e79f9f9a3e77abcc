// The products of a stage-2 update with each register kernel (autodiff/gemm_kernel.hpp): Eigen's,
// apes's AVX2 and apes's AVX-512 (where the CPU has it), all with the same bits. The shapes are
// those of a quick-preset CorridorMaze update on semi-sparse-4 (16 episodes of 61 rows, hidden
// 128): a critic layer forward (976x128 by 128x128), its two backward products (dX = dY W^T,
// dW = X^T dY), the first layer's action part (depth 2), a policy head (40 outputs), and the
// paper preset's 3840x512x512, on one thread. The kernels run in turn within one process, and the summary
// prints each one's time over Eigen's, so the ratios come from one run on a noisy machine.
//
//   build/benchmarks/bench_gemm_kernel                 # all, with the ratio table at the end
//   build/benchmarks/bench_gemm_kernel --benchmark_filter=fwd
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "apes/autodiff/gemm.hpp"
#include "apes/core/rng.hpp"

namespace {

using apes::Index;
using apes::MatrixR;
using apes::ad::GemmKernel;
using apes::ad::Trans;

struct Shape {
  const char* name;
  Index m, k, n;  // C (m x n) = op(A) (m x k) op(B) (k x n)
  Trans ta, tb;
};

const Shape kShapes[] = {
    {"fwd/976x128x128", 976, 128, 128, Trans::No, Trans::No},
    {"dX/976x128x128", 976, 128, 128, Trans::No, Trans::Yes},
    {"dW/128x976x128", 128, 976, 128, Trans::Yes, Trans::No},
    {"fwd/976x2x128", 976, 2, 128, Trans::No, Trans::No},
    {"fwd/976x128x40", 976, 128, 40, Trans::No, Trans::No},
    {"fwd/3840x512x512", 3840, 512, 512, Trans::No, Trans::No},
    // SAC on Pendulum (bench_sac_pendulum: batch 100, hidden 64): a first layer (depth 4) and
    // the output layer's dX = dY W^T (depth 1).
    {"fwd/100x4x64", 100, 4, 64, Trans::No, Trans::No},
    {"dX/100x1x64", 100, 1, 64, Trans::No, Trans::Yes},
};

MatrixR uniform(apes::Rng& rng, Index r, Index c) {
  MatrixR m(r, c);
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = float(rng.uniform()) * 2 - 1;
  return m;
}

std::map<std::string, double> g_seconds;  // "<shape>|<kernel>" -> seconds per product

void run(benchmark::State& state, const Shape& s, GemmKernel kernel) {
  apes::Rng rng(7);
  const MatrixR a = s.ta == Trans::No ? uniform(rng, s.m, s.k) : uniform(rng, s.k, s.m);
  const MatrixR b = s.tb == Trans::No ? uniform(rng, s.k, s.n) : uniform(rng, s.n, s.k);
  MatrixR c;
  apes::ad::GemmWorkspace<float> ws;
  apes::ad::set_gemm_kernel(kernel);
  apes::ad::gemm(c, a, s.ta, b, s.tb, 1.0f, false, ws);
  for (auto _ : state) {
    apes::ad::gemm(c, a, s.ta, b, s.tb, 1.0f, false, ws);
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  apes::ad::set_gemm_kernel(GemmKernel::automatic);
  const double flops = 2.0 * double(s.m) * double(s.k) * double(s.n);
  state.counters["GFLOP/s"] =
      benchmark::Counter(flops * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel("one thread");
}

class Recorder : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs)
      if (r.run_type == Run::RT_Iteration && r.iterations > 0)
        g_seconds[r.benchmark_name().substr(0, r.benchmark_name().find("/min_time"))] =
            r.real_accumulated_time / double(r.iterations);
    ConsoleReporter::ReportRuns(runs);
  }
};

}  // namespace

int main(int argc, char** argv) {
  Eigen::setNbThreads(1);  // one thread, as a sweep's runs: the kernels, not the panels
  std::vector<GemmKernel> kernels = {GemmKernel::eigen};
  for (GemmKernel k : {GemmKernel::avx2, GemmKernel::avx512})
    if (apes::ad::detail::gemm_kernel_available(k)) kernels.push_back(k);
  for (const Shape& s : kShapes)
    for (GemmKernel k : kernels)
      benchmark::RegisterBenchmark(
          (std::string(s.name) + "/" + apes::ad::gemm_kernel_name(k)).c_str(),
          [&s, k](benchmark::State& st) { run(st, s, k); })
          ->MinTime(0.2);
  benchmark::Initialize(&argc, argv);
  Recorder reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  std::printf("\ntime over Eigen's kernel (same bits; automatic = %s on this CPU)\n",
              apes::ad::gemm_kernel_name(apes::ad::gemm_kernel()));
  for (const Shape& s : kShapes) {
    const auto base = g_seconds.find(std::string(s.name) + "/eigen");
    if (base == g_seconds.end()) continue;
    std::printf("  %-18s", s.name);
    for (GemmKernel k : kernels) {
      const auto it = g_seconds.find(std::string(s.name) + "/" + apes::ad::gemm_kernel_name(k));
      if (it != g_seconds.end())
        std::printf("  %s %.2fx", apes::ad::gemm_kernel_name(k), it->second / base->second);
    }
    std::printf("\n");
  }
  benchmark::Shutdown();
  return 0;
}
