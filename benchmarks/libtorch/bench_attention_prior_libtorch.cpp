// bench_attention_prior_libtorch: the step of bench_attention_prior written with libtorch's C++
// API, as a PyTorch user would write APES's attention prior (issue 8, section 2). Same cases,
// names and counters as bench_attention_prior; scripts/bench_vs_libtorch.sh runs both and prints
// apes / libtorch per case.
//
// The same work (benchmarks/attention_prior.hpp): the same shapes and batch; the mask as
// igf::Mask parameterises it (x * exp(l - max l), entropy of softmax(l) with weight alpha_m);
// the network as torch::nn::Linear layers with ReLU; the exact categorical KL to pi's logits,
// averaged over the valid rows; torch::optim::Adam with apes's hyperparameters (lr 3e-4,
// betas 0.9 / 0.999, eps 1e-8, no weight decay), one optimiser for the network and one for the
// mask, as stage 1 has. The flop count is the same: libtorch's autograd computes the input
// gradient of the first layer only when the mask needs it, as apes's tape does.
//
// Before timing, main() copies the initial weights of apes's prior into the torch modules and
// checks on a 128-row batch (masked and plain) that both give the same loss and the same
// gradients, and that both Adams make the same update from the same gradients (float
// tolerances), and refuses to run otherwise.
//
// --torch_threads=N calls torch::set_num_threads(N) first (libtorch's intra-op threads; its
// default is one per core). OpenBLAS's threads follow OPENBLAS_NUM_THREADS.

#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "attention_prior.hpp"

namespace {

using apes::Index;
using apes::MatrixR;
using apes::Real;
namespace ab = apes::bench;

/// A row-major apes matrix as a (copied) float tensor.
torch::Tensor to_tensor(const MatrixR& m) {
  return torch::from_blob(const_cast<Real*>(m.data()), {m.rows(), m.cols()}, torch::kFloat32)
      .clone();
}
/// A tensor as a row-major apes matrix.
MatrixR to_matrix(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().contiguous().to(torch::kFloat32);
  const Index rows = c.dim() == 1 ? 1 : c.size(0), cols = c.dim() == 1 ? c.size(0) : c.size(1);
  MatrixR m(rows, cols);
  std::memcpy(m.data(), c.data_ptr<float>(), std::size_t(m.size()) * sizeof(float));
  return m;
}

std::unique_ptr<torch::optim::Adam> make_adam(std::vector<torch::Tensor> params, double lr) {
  return std::make_unique<torch::optim::Adam>(
      std::move(params),
      torch::optim::AdamOptions(lr).betas(std::make_tuple(0.9, 0.999)).eps(1e-8).weight_decay(0));
}

/// The prior, its loss and its optimisers in libtorch.
class TorchStep {
 public:
  /// The initial weights are apes's (Linear weights are stored out x in in torch).
  template <class P>
  TorchStep(ab::ApesStep<P>& init, const ab::Problem& p)
      : masked_(ab::ApesStep<P>::masked),
        l0_(torch::nn::LinearOptions(ab::kIn, ab::kHidden)),
        l1_(torch::nn::LinearOptions(ab::kHidden, ab::kHidden)),
        l2_(torch::nn::LinearOptions(ab::kHidden, ab::kLatents)) {
    const auto layers = init.net().high().parameters();  // w0, b0, w1, b1, w2, b2
    torch::nn::Linear* mine[3] = {&l0_, &l1_, &l2_};
    {
      torch::NoGradGuard no_grad;
      for (std::size_t l = 0; l < 3; ++l) {
        (*mine[l])->weight.copy_(to_tensor(layers[2 * l]->value).t());
        (*mine[l])->bias.copy_(to_tensor(layers[2 * l + 1]->value).reshape({-1}));
      }
    }
    std::vector<torch::Tensor> net;
    for (auto* m : mine)
      for (auto& t : (*m)->parameters()) net.push_back(t);
    opt_ = make_adam(net, ab::kLr);
    if constexpr (ab::ApesStep<P>::masked) {
      mask_ = to_tensor(init.net().high().mask().parameter().value).requires_grad_(true);
      mask_opt_ = make_adam({mask_}, ab::kMaskLr);
    }
    set_problem(p);
  }

  void set_problem(const ab::Problem& p) {
    x_ = to_tensor(p.x);
    pi_logits_ = to_tensor(p.pi_logits);
    valid_ = to_tensor(p.valid);
  }

  torch::Tensor logits(const torch::Tensor& x) {
    torch::Tensor h = x;
    if (masked_) h = x * torch::exp(mask_ - mask_.max());
    h = torch::relu(l0_->forward(h));
    h = torch::relu(l1_->forward(h));
    return l2_->forward(h);
  }
  torch::Tensor loss() {
    const torch::Tensor logq = torch::log_softmax(logits(x_), 1);
    const torch::Tensor logp = torch::log_softmax(pi_logits_, 1);
    const torch::Tensor kl = (torch::exp(logp) * (logp - logq)).sum(1, true);
    torch::Tensor loss = (kl * valid_).sum() / valid_.sum() * ab::kBeta0;
    if (masked_) {
      const torch::Tensor lm = torch::log_softmax(mask_, 1);
      loss = loss + ab::kAlphaM * -(torch::exp(lm) * lm).sum();
    }
    return loss;
  }
  float loss_and_grad() {
    opt_->zero_grad();
    if (masked_) mask_opt_->zero_grad();
    torch::Tensor l = loss();
    l.backward();
    return l.item<float>();
  }
  void adam_step() {
    opt_->step();
    if (masked_) mask_opt_->step();
  }
  float step() {
    const float l = loss_and_grad();
    adam_step();
    return l;
  }
  /// The batch-1 forward without autograd (the rollout path): 10 logits.
  torch::Tensor forward1(const torch::Tensor& x1) {
    torch::InferenceMode guard;
    return logits(x1);
  }

  /// Parameters in apes's order and layout: w0 (in x out), b0, w1, b1, w2, b2[, mask].
  std::vector<MatrixR> values() const { return collect(false); }
  std::vector<MatrixR> grads() const { return collect(true); }

 private:
  std::vector<MatrixR> collect(bool grad) const {
    std::vector<MatrixR> out;
    const torch::nn::Linear* mine[3] = {&l0_, &l1_, &l2_};
    for (auto* m : mine) {
      const auto& w = (*m)->weight;
      const auto& b = (*m)->bias;
      out.push_back(to_matrix((grad ? w.grad() : w).t()));
      out.push_back(to_matrix((grad ? b.grad() : b).reshape({1, -1})));
    }
    if (masked_) out.push_back(to_matrix(grad ? mask_.grad() : mask_));
    return out;
  }

  bool masked_;
  torch::nn::Linear l0_, l1_, l2_;
  torch::Tensor mask_;
  std::unique_ptr<torch::optim::Adam> opt_, mask_opt_;
  torch::Tensor x_, pi_logits_, valid_;
};

// --- the check -------------------------------------------------------------------------------

double rel_err(const MatrixR& a, const MatrixR& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return INFINITY;
  const double scale = std::max(double(b.cwiseAbs().maxCoeff()), 1e-30);
  return double((a - b).cwiseAbs().maxCoeff()) / scale;
}

/// One loss, gradient and Adam step in both; returns false (and says why) if they differ.
template <class P>
bool check(const char* name) {
  const ab::Problem p = ab::make_problem(ab::kSmallRows);
  ab::ApesStep<P> apes_step;
  TorchStep torch_step(apes_step, p);
  const double la = apes_step.loss_and_grad(p);
  const double lt = torch_step.loss_and_grad();
  auto params = apes_step.net().all_parameters();  // w0, b0, w1, b1, w2, b2[, mask]
  const std::vector<MatrixR> gt = torch_step.grads();
  double grad_err = 0, value_err = 0;
  for (std::size_t i = 0; i < params.size(); ++i)
    grad_err = std::max(grad_err, rel_err(params[i]->grad, gt[i]));
  // Adam from the same gradients: apes's optimiser gets libtorch's (the gradients agree to float
  // rounding, but an update g / (sqrt(v) + eps) with |g| near eps would amplify that rounding).
  std::vector<MatrixR> before;
  for (std::size_t i = 0; i < params.size(); ++i) {
    before.push_back(params[i]->value);
    params[i]->grad = gt[i];
  }
  apes_step.adam_step();
  torch_step.adam_step();
  const std::vector<MatrixR> vt = torch_step.values();
  // Compare the updates (the change Adam made), relative to their own size.
  for (std::size_t i = 0; i < params.size(); ++i)
    value_err = std::max(value_err, rel_err(params[i]->value - before[i], vt[i] - before[i]));
  const double loss_err = std::abs(la - lt) / std::max(std::abs(lt), 1e-30);
  // Float32 on both sides with different summation orders: 1e-4 on the loss, 1e-3 on the
  // gradients and on Adam's update (max error over a matrix relative to its largest entry).
  const bool ok = loss_err < 1e-4 && grad_err < 1e-3 && value_err < 1e-3;
  char msg[320];
  std::snprintf(msg, sizeof msg,
                "check %-6s loss apes %.7g libtorch %.7g (rel err %.1e), max grad rel err %.1e, "
                "max Adam update rel err %.1e: %s",
                name, la, lt, loss_err, grad_err, value_err, ok ? "ok" : "FAILED");
  std::cerr << msg << "\n";
  benchmark::AddCustomContext(std::string("check ") + name, msg);
  return ok;
}

// --- benchmarks ------------------------------------------------------------------------------

double g_peak_gflops = 0;

void set_counters(benchmark::State& state, double flops_per_iter, double seconds) {
  const double gflops = flops_per_iter * double(state.iterations()) / seconds * 1e-9;
  state.counters["GFLOP/s"] = gflops;
  if (g_peak_gflops > 0) state.counters["peak"] = gflops / g_peak_gflops;
}
double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void bm_sgemm(benchmark::State& state) {
  torch::manual_seed(9);
  const torch::Tensor a = torch::randn({ab::kGemmM, ab::kGemmK});
  const torch::Tensor b = torch::randn({ab::kGemmK, ab::kGemmN});
  torch::Tensor c = torch::empty({ab::kGemmM, ab::kGemmN});
  torch::mm_out(c, a, b);
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    torch::mm_out(c, a, b);
    benchmark::DoNotOptimize(c.data_ptr<float>());
    benchmark::ClobberMemory();
  }
  const double s = since(t0);
  const double gflops = ab::gemm_flops() * double(state.iterations()) / s * 1e-9;
  if (gflops > g_peak_gflops) g_peak_gflops = gflops;
  set_counters(state, ab::gemm_flops(), s);
}

template <class P>
void bm_step(benchmark::State& state, Index rows) {
  const ab::Problem p = ab::make_problem(rows);
  ab::ApesStep<P> init;
  TorchStep step(init, p);
  for (int i = 0; i < 3; ++i) step.step();
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) benchmark::DoNotOptimize(step.step());
  set_counters(state, ab::step_flops(rows, ab::ApesStep<P>::masked), since(t0));
}

template <class P>
void bm_forward1(benchmark::State& state) {
  const ab::Problem p = ab::make_problem(1);
  ab::ApesStep<P> init;
  TorchStep step(init, p);
  const torch::Tensor x1 = to_tensor(p.x);
  step.forward1(x1);
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) {
    torch::Tensor y = step.forward1(x1);
    benchmark::DoNotOptimize(y.data_ptr<float>());
  }
  set_counters(state, ab::forward1_flops(), since(t0));
}

}  // namespace

int main(int argc, char** argv) {
  int torch_threads = 0;
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    constexpr const char* flag = "--torch_threads=";
    if (std::strncmp(argv[i], flag, std::strlen(flag)) == 0)
      torch_threads = std::atoi(argv[i] + std::strlen(flag));
    else
      argv[kept++] = argv[i];
  }
  argc = kept;
  benchmark::Initialize(&argc, argv, [] {
    benchmark::PrintDefaultHelp();
    std::fprintf(stdout, "          [--torch_threads=<n>]  (torch::set_num_threads(n) first)\n");
  });
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  if (torch_threads > 0) torch::set_num_threads(torch_threads);

  const bool ok = check<ab::MaskedPrior>("masked") && check<ab::PlainPrior>("plain");
  if (!ok) {
    std::cerr << "bench_attention_prior_libtorch: ABORTING: the libtorch step and the apes step "
                 "disagree; the timings would compare different computations.\n";
    return 2;
  }
  benchmark::AddCustomContext("library", "libtorch " TORCH_VERSION);
  benchmark::AddCustomContext("torch_threads", std::to_string(torch::get_num_threads()));
  const char* coretype = std::getenv("OPENBLAS_CORETYPE");
  benchmark::AddCustomContext("OPENBLAS_CORETYPE", coretype ? coretype : "(unset)");
  const char* blas_threads = std::getenv("OPENBLAS_NUM_THREADS");
  benchmark::AddCustomContext("OPENBLAS_NUM_THREADS", blas_threads ? blas_threads : "(unset)");

  benchmark::RegisterBenchmark("sgemm/3840x512x512", bm_sgemm)
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
  for (Index rows : {ab::kLargeRows, ab::kSmallRows}) {
    const std::string r = std::to_string(rows);
    const auto unit = rows == ab::kLargeRows ? benchmark::kMillisecond : benchmark::kMicrosecond;
    benchmark::RegisterBenchmark(("step/masked/" + r).c_str(),
                                 [rows](benchmark::State& s) { bm_step<ab::MaskedPrior>(s, rows); })
        ->Unit(unit)
        ->UseRealTime();
    benchmark::RegisterBenchmark(("step/plain/" + r).c_str(),
                                 [rows](benchmark::State& s) { bm_step<ab::PlainPrior>(s, rows); })
        ->Unit(unit)
        ->UseRealTime();
  }
  benchmark::RegisterBenchmark("forward1/masked", bm_forward1<ab::MaskedPrior>)
      ->Unit(benchmark::kMicrosecond)
      ->UseRealTime();
  benchmark::RegisterBenchmark("forward1/plain", bm_forward1<ab::PlainPrior>)
      ->Unit(benchmark::kMicrosecond)
      ->UseRealTime();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
