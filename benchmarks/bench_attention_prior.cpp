// bench_attention_prior: APES's attention prior's training step (forward, backward, Adam) at the
// paper's sizes, with apes's own modules as stage 1 uses them (issue 8, section 1). The workload
// is defined in benchmarks/attention_prior.hpp; benchmarks/libtorch/ times the same step written
// with libtorch (scripts/bench_vs_libtorch.sh prints the ratios).
//
// Cases (the names are shared with the libtorch benchmark):
//   sgemm/3840x512x512   ad::gemm, the product the tape uses, at the hidden layer's shape: the
//                        machine's sgemm peak as apes reaches it, measured in the same run
//   step/masked/3840     the `apes` prior (learnt mask), 128 episodes x 30 steps
//   step/plain/3840      the same network without the mask (`apes-h20`)
//   step/masked/128, step/plain/128
//   forward1/masked, forward1/plain   the tape-free batch-1 forward (rollouts)
// Counters: GFLOP/s (the products' flops, 2 m n k each, over wall time) and peak, the fraction
// of the sgemm case's best GFLOP/s in this run. Time is wall-clock (UseRealTime): the products
// run on the OpenMP threads. JSON: --benchmark_out=<file> --benchmark_out_format=json.

#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "attention_prior.hpp"

namespace {

using apes::Index;
using apes::MatrixR;
using apes::Real;
namespace ab = apes::bench;
namespace ad = apes::ad;

double g_peak_gflops = 0;  // best sgemm GFLOP/s seen in this run

/// Sets GFLOP/s (over the loop's wall time) and, once the sgemm case has run, the fraction of
/// its peak.
void set_counters(benchmark::State& state, double flops_per_iter, double seconds) {
  const double gflops = flops_per_iter * double(state.iterations()) / seconds * 1e-9;
  state.counters["GFLOP/s"] = gflops;
  if (g_peak_gflops > 0) state.counters["peak"] = gflops / g_peak_gflops;
}

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void bm_sgemm(benchmark::State& state) {
  apes::Rng rng(ab::kSeed, 9);
  MatrixR a(ab::kGemmM, ab::kGemmK), b(ab::kGemmK, ab::kGemmN), c;
  for (Index i = 0; i < a.size(); ++i) a.data()[i] = Real(rng.normal());
  for (Index i = 0; i < b.size(); ++i) b.data()[i] = Real(rng.normal());
  ad::GemmWorkspace<Real> ws;
  ad::gemm(c, a, ad::Trans::No, b, ad::Trans::No, Real(1), false, ws);  // warm-up: buffers
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    ad::gemm(c, a, ad::Trans::No, b, ad::Trans::No, Real(1), false, ws);
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  const double s = since(t0);
  const double gflops = ab::gemm_flops() * double(state.iterations()) / s * 1e-9;
  if (gflops > g_peak_gflops) g_peak_gflops = gflops;
  set_counters(state, ab::gemm_flops(), s);
}

template <class Step>
void bm_step(benchmark::State& state, Index rows) {
  const ab::Problem p = ab::make_problem(rows);
  Step step;
  for (int i = 0; i < 3; ++i) step.step(p);  // the tape's and Adam's buffers exist from here on
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) benchmark::DoNotOptimize(step.step(p));
  set_counters(state, ab::step_flops(rows, Step::masked), since(t0));
}

template <class Step>
void bm_forward1(benchmark::State& state) {
  const ab::Problem p = ab::make_problem(1);
  Step step;
  step.forward1(p.x);
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    benchmark::DoNotOptimize(step.forward1(p.x).data());
    benchmark::ClobberMemory();
  }
  set_counters(state, ab::forward1_flops(), since(t0));
}

std::string gemm_mode() {
#ifdef EIGEN_USE_BLAS
  return "EIGEN_USE_BLAS (Eigen's products routed to the linked BLAS)";
#else
  return "Eigen's own gemm kernels (ad::gemm)";
#endif
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::AddCustomContext("library", "apes");
  benchmark::AddCustomContext("gemm", gemm_mode());
  benchmark::AddCustomContext("eigen_threads", std::to_string(Eigen::nbThreads()));
  const char* coretype = std::getenv("OPENBLAS_CORETYPE");
  benchmark::AddCustomContext("OPENBLAS_CORETYPE", coretype ? coretype : "(unset)");

  benchmark::RegisterBenchmark("sgemm/3840x512x512", bm_sgemm)
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
  for (Index rows : {ab::kLargeRows, ab::kSmallRows}) {
    const std::string r = std::to_string(rows);
    const auto unit = rows == ab::kLargeRows ? benchmark::kMillisecond : benchmark::kMicrosecond;
    benchmark::RegisterBenchmark(("step/masked/" + r).c_str(),
                                 [rows](benchmark::State& s) { bm_step<ab::MaskedStep>(s, rows); })
        ->Unit(unit)
        ->UseRealTime();
    benchmark::RegisterBenchmark(("step/plain/" + r).c_str(),
                                 [rows](benchmark::State& s) { bm_step<ab::PlainStep>(s, rows); })
        ->Unit(unit)
        ->UseRealTime();
  }
  benchmark::RegisterBenchmark("forward1/masked", bm_forward1<ab::MaskedStep>)
      ->Unit(benchmark::kMicrosecond)
      ->UseRealTime();
  benchmark::RegisterBenchmark("forward1/plain", bm_forward1<ab::PlainStep>)
      ->Unit(benchmark::kMicrosecond)
      ->UseRealTime();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
