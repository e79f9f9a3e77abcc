// bench_autodiff: one training step of the attention prior, on the apes tape and written by hand.
//
// Issue 2, section 5. The step (forward, backward, Adam) of the attention prior pi^H_0 with its
// soft-attention information gating function (paper, section 4: IGF(x) = m ⊙ x with a learnt
// mask m, whose entropy H(m), m turned into a distribution by a softmax, L_APES penalises with
// weight alpha_m). The issue defines the benchmark's mask as 120 softmax(logits); it is kept
// here as the definition of the workload:
//
//   p      = softmax(mask logits)                        1 x 120
//   Xm     = X ⊙ (120 p)                                 rows x 120 (broadcast down the rows)
//   Z      = MLP(Xm): 120 -> 512 -> 512 -> 10, ReLU hidden, linear output (appendix D)
//   loss   = -mean_i log_softmax(Z)_i,t_i + 0.1 H(p),    H(p) = -sum_j p_j log p_j
//
// with Adam (3e-4) on every parameter, at rows = 3840 and 128, plus a batch-1 forward without a
// tape (mask, MLP, log-softmax). Each has a reference written by hand in plain Eigen below
// (forward, hand-derived backward, fused Adam, all buffers preallocated). Before anything is
// timed, main() checks once that both paths give the same loss, the same gradients and the same
// Adam update (in double and in float) and refuses to run if they do not.
//
// After the benchmarks, a summary prints the ratios the targets are stated in
// (autodiff / hand <= 1.10 at 3840 rows, <= 1.25 at 128 rows), the batch-1 forward times, the
// achieved GFLOP/s and the sgemm peak measured in the same run (3840x512x512). Times are
// medians over --benchmark_repetitions when given. The summary goes to stdout with the console
// format and to stderr otherwise (so --benchmark_format=json keeps stdout one JSON document);
// --summary_out=<file> also writes it as JSON.

// GCC 12 on AVX-512 machines warns about its own intrinsics (`__m512 __Y = __Y;` in
// avx512fintrin.h, GCC bug 105593, fixed in GCC 13) wherever Eigen's packet code is inlined; the
// same false positive is silenced for the autodiff tests in tests/autodiff/extra.cmake.
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ < 13
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif

#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "apes/autodiff.hpp"
#include "apes/core.hpp"
#include "apes/nn.hpp"

namespace {

using apes::Index;
using apes::Matrix;
namespace ad = apes::ad;
namespace nn = apes::nn;

constexpr Index kIn = 120;
constexpr Index kHidden = 512;
constexpr Index kClasses = 10;
constexpr double kEntropyWeight = 0.1;  // weight of H(softmax(mask logits)) in the loss
constexpr Index kLargeRows = 3840;
constexpr Index kSmallRows = 128;
constexpr std::uint64_t kSeed = 2023;

/// Floating-point operations of the step's nine matrix products: the forward pass, the weight
/// gradients and the input gradients of all three layers (the first layer's input gradient is
/// needed because the mask is learnt). Elementwise work is not counted.
double step_flops(Index rows) {
  const double per_row = 2.0 * double(kIn * kHidden + kHidden * kHidden + kHidden * kClasses);
  return 3.0 * double(rows) * per_row;
}
constexpr Index kGemmM = 3840, kGemmK = 512, kGemmN = 512;
double gemm_flops() { return 2.0 * double(kGemmM) * double(kGemmK) * double(kGemmN); }

// --- problem -------------------------------------------------------------------------------

template <class S>
struct Batch {
  Matrix<S> x;                 // rows x 120
  std::vector<Index> targets;  // rows, in [0, 10)
};

template <class S>
Batch<S> make_batch(Index rows) {
  apes::Rng rng(kSeed, 3);
  Batch<S> b;
  b.x.resize(rows, kIn);
  for (Index i = 0; i < b.x.size(); ++i) b.x.data()[i] = S(rng.normal());
  b.targets.resize(std::size_t(rows));
  for (auto& t : b.targets) t = Index(rng.below(std::uint64_t(kClasses)));
  return b;
}

/// The prior's network, identical (up to rounding) for every scalar type.
template <class S>
nn::Mlp<S> make_mlp() {
  apes::Rng rng(kSeed, 1);
  return nn::Mlp<S>(nn::MlpConfig{.in = kIn, .hidden = {kHidden, kHidden}, .out = kClasses}, rng,
                    "prior");
}

/// Mask logits away from uniform (at uniform logits the entropy gradient vanishes and would not
/// be checked).
template <class S>
Matrix<S> make_mask_logits() {
  apes::Rng rng(kSeed, 2);
  Matrix<S> m(1, kIn);
  for (Index j = 0; j < kIn; ++j) m(0, j) = S(0.5 * rng.normal());
  return m;
}

const nn::AdamConfig kAdam{.lr = 3e-4};

// --- the step on the apes tape ------------------------------------------------------------

template <class S>
class AutodiffStep {
 public:
  AutodiffStep() : mlp_(make_mlp<S>()), mask_("prior.mask", make_mask_logits<S>()), adam_(kAdam) {
    params_ = mlp_.parameters();
    params_.push_back(&mask_);
  }
  AutodiffStep(const AutodiffStep&) = delete;  // params_ points into this object
  AutodiffStep& operator=(const AutodiffStep&) = delete;

  /// Records the forward pass on a cleared tape; returns the loss node.
  ad::Var<S> forward(const Matrix<S>& x, std::span<const Index> targets) {
    tape_.clear();
    const ad::Var<S> logits = mask_.on(tape_);
    const ad::Var<S> p = ad::softmax_rows(logits);
    const ad::Var<S> xm = tape_.constant(x) * (p * S(kIn));
    const ad::Var<S> z = mlp_.forward(tape_, xm);
    const ad::Var<S> nll = -ad::mean(ad::gather_rows(ad::log_softmax_rows(z), targets));
    const ad::Var<S> entropy = -ad::sum(p * ad::log_softmax_rows(logits));
    return nll + S(kEntropyWeight) * entropy;
  }
  /// Forward and backward; the gradients are left in the parameters. Returns the loss.
  S loss_and_grad(const Matrix<S>& x, std::span<const Index> targets) {
    nn::zero_grad(params_);
    const ad::Var<S> loss = forward(x, targets);
    tape_.backward(loss);
    return loss.value()(0, 0);
  }
  void adam_step() { adam_.step(params_); }
  S step(const Matrix<S>& x, std::span<const Index> targets) {
    const S loss = loss_and_grad(x, targets);
    adam_step();
    return loss;
  }

  /// Tape-free batch-1 forward: log-probabilities of the 10 outcomes for one input row.
  const Matrix<S>& forward1(const Matrix<S>& x1) {
    ad::eval::softmax_rows(mask_.value, p1_);
    xm1_.resize(1, kIn);
    xm1_.array() = x1.array() * (S(kIn) * p1_.array());
    ad::eval::log_softmax_rows(mlp_.forward(xm1_, ws_), out1_);
    return out1_;
  }

  const nn::Mlp<S>& mlp() const { return mlp_; }
  const nn::Parameter<S>& mask() const { return mask_; }

 private:
  nn::Mlp<S> mlp_;
  nn::Parameter<S> mask_;
  nn::ParameterList<S> params_;
  nn::Adam<S> adam_;
  ad::Tape<S> tape_;
  nn::MlpWorkspace<S> ws_;
  Matrix<S> p1_, xm1_, out1_;
};

// --- the same step by hand, plain Eigen ------------------------------------------------------

/// out = in W + b, then ReLU when Relu; bias and activation in one pass after the product.
template <bool Relu, class S>
void affine(const Matrix<S>& in, const Matrix<S>& w, const Matrix<S>& b, Matrix<S>& out) {
  out.noalias() = in * w;
  const Index n = out.rows(), m = out.cols();
  const S* bias = b.data();
  for (Index i = 0; i < n; ++i) {
    S* row = out.data() + i * m;
    for (Index j = 0; j < m; ++j) {
      const S v = row[j] + bias[j];
      row[j] = Relu ? (v > S(0) ? v : S(0)) : v;
    }
  }
}

/// d <- d where a > 0 (a is a ReLU output) else 0, and gb = column sums of the result: the ReLU
/// backward and the bias gradient in one pass.
template <class S>
void relu_backward(Matrix<S>& d, const Matrix<S>& a, Matrix<S>& gb) {
  const Index n = d.rows(), m = d.cols();
  gb.setZero(1, m);
  S* g = gb.data();
  for (Index i = 0; i < n; ++i) {
    S* dr = d.data() + i * m;
    const S* ar = a.data() + i * m;
    for (Index j = 0; j < m; ++j) {
      const S v = ar[j] > S(0) ? dr[j] : S(0);
      dr[j] = v;
      g[j] += v;
    }
  }
}

/// One bias-corrected Adam update of w, fused: m, v and w are updated chunk by chunk so each
/// element is read and written once (a chunk of the five arrays stays in L1).
template <class S>
void adam_update(Matrix<S>& w, const Matrix<S>& g, Matrix<S>& m, Matrix<S>& v, S b1, S b2,
                 S step_size, S inv_sqrt_bc2, S eps) {
  using Array = Eigen::Array<S, Eigen::Dynamic, 1>;
  constexpr Index kChunk = 512;
  const Index size = w.size();
  for (Index k = 0; k < size; k += kChunk) {
    const Index len = std::min(kChunk, size - k);
    Eigen::Map<Array> wk(w.data() + k, len), mk(m.data() + k, len), vk(v.data() + k, len);
    const Eigen::Map<const Array> gk(g.data() + k, len);
    mk = b1 * mk + (S(1) - b1) * gk;
    vk = b2 * vk + (S(1) - b2) * gk.square();
    wk -= step_size * mk / (vk.sqrt() * inv_sqrt_bc2 + eps);
  }
}

template <class S>
class HandStep {
 public:
  explicit HandStep(const nn::Mlp<S>& init, const Matrix<S>& mask_logits) : mask_(mask_logits) {
    for (std::size_t l = 0; l < 3; ++l) {
      w_[l] = init.layers()[l].weight.value;
      b_[l] = init.layers()[l].bias.value;
      gw_[l].setZero(w_[l].rows(), w_[l].cols());
      gb_[l].setZero(1, b_[l].cols());
      mw_[l] = vw_[l] = gw_[l];
      mb_[l] = vb_[l] = gb_[l];
    }
    gmask_.setZero(1, kIn);
    mm_ = vm_ = gmask_;
  }

  /// Forward and hand-derived backward; gradients are assigned (not accumulated).
  S loss_and_grad(const Matrix<S>& x, std::span<const Index> targets) {
    const S loss = forward(x, targets);
    backward(x);
    return loss;
  }

  /// The forward pass, the loss, and dL/dZ (computed in the same pass over the logits).
  S forward(const Matrix<S>& x, std::span<const Index> targets) {
    const Index n = x.rows();
    // Mask: p = softmax(logits), log p, H(p), scale = 120 p.
    const S mx = mask_.maxCoeff();
    const S lse_mask = mx + std::log((mask_.array() - mx).exp().sum());
    logp_.array() = mask_.array() - lse_mask;
    p_.array() = logp_.array().exp();
    const S entropy = -(p_.array() * logp_.array()).sum();
    scale_ = S(kIn) * p_;

    // Forward.
    xm_.resize(n, kIn);
    for (Index i = 0; i < n; ++i) xm_.row(i) = x.row(i).cwiseProduct(scale_);
    affine<true>(xm_, w_[0], b_[0], a0_);
    affine<true>(a0_, w_[1], b_[1], a1_);
    affine<false>(a1_, w_[2], b_[2], z_);

    // Cross-entropy and dZ = (softmax(Z) - onehot(t)) / n, one pass over the rows.
    dz_.resize(n, kClasses);
    const S inv_n = S(1) / S(n);
    S nll = 0;
    for (Index i = 0; i < n; ++i) {
      const S* zr = z_.data() + i * kClasses;
      S* dr = dz_.data() + i * kClasses;
      S m = zr[0];
      for (Index j = 1; j < kClasses; ++j) m = std::max(m, zr[j]);
      S total = 0;
      for (Index j = 0; j < kClasses; ++j) total += (dr[j] = std::exp(zr[j] - m));
      const Index t = targets[std::size_t(i)];
      nll += m + std::log(total) - zr[t];
      const S f = inv_n / total;
      for (Index j = 0; j < kClasses; ++j) dr[j] *= f;
      dr[t] -= inv_n;
    }
    entropy_ = entropy;
    return nll * inv_n + S(kEntropyWeight) * entropy;
  }

  /// The backward pass from dL/dZ (left by forward) to every parameter's gradient.
  void backward(const Matrix<S>& x) {
    const Index n = x.rows();
    const S entropy = entropy_;
    // Backward through the MLP.
    gw_[2].noalias() = a1_.transpose() * dz_;
    gb_[2] = dz_.colwise().sum();
    da1_.noalias() = dz_ * w_[2].transpose();
    relu_backward(da1_, a1_, gb_[1]);
    gw_[1].noalias() = a0_.transpose() * da1_;
    da0_.noalias() = da1_ * w_[1].transpose();
    relu_backward(da0_, a0_, gb_[0]);
    gw_[0].noalias() = xm_.transpose() * da0_;
    dxm_.noalias() = da0_ * w_[0].transpose();

    // Backward through the mask: dL/dscale = column sums of dXm ⊙ X, dp = 120 dscale; the
    // softmax backward p ⊙ (dp - <p, dp>); the entropy term d(0.1 H)/dlogits = -0.1 p ⊙ (log p +
    // H).
    dscale_.setZero(1, kIn);
    for (Index i = 0; i < n; ++i) dscale_ += dxm_.row(i).cwiseProduct(x.row(i));
    dp_ = S(kIn) * dscale_;
    const S pdp = (p_.array() * dp_.array()).sum();
    gmask_.array() = p_.array() * (dp_.array() - pdp) -
                     S(kEntropyWeight) * p_.array() * (logp_.array() + entropy);
  }

  /// Adam, as nn::Adam computes it, fused into one pass per parameter.
  void adam_step() {
    ++t_;
    const double bc1 = 1.0 - std::pow(kAdam.beta1, double(t_));
    const double bc2 = 1.0 - std::pow(kAdam.beta2, double(t_));
    const S b1 = S(kAdam.beta1), b2 = S(kAdam.beta2), eps = S(kAdam.eps);
    const S step_size = S(kAdam.lr / bc1), inv_sqrt_bc2 = S(1.0 / std::sqrt(bc2));
    for (std::size_t l = 0; l < 3; ++l) {
      adam_update(w_[l], gw_[l], mw_[l], vw_[l], b1, b2, step_size, inv_sqrt_bc2, eps);
      adam_update(b_[l], gb_[l], mb_[l], vb_[l], b1, b2, step_size, inv_sqrt_bc2, eps);
    }
    adam_update(mask_, gmask_, mm_, vm_, b1, b2, step_size, inv_sqrt_bc2, eps);
  }
  S step(const Matrix<S>& x, std::span<const Index> targets) {
    const S loss = loss_and_grad(x, targets);
    adam_step();
    return loss;
  }

  /// Tape-free batch-1 forward: log-probabilities of the 10 outcomes for one input row.
  const Matrix<S>& forward1(const Matrix<S>& x1) {
    const S mx = mask_.maxCoeff();
    p1_.array() = (mask_.array() - mx).exp();
    p1_ *= S(kIn) / p1_.sum();
    xm1_.array() = x1.array() * p1_.array();
    affine<true>(xm1_, w_[0], b_[0], h0_1_);
    affine<true>(h0_1_, w_[1], b_[1], h1_1_);
    affine<false>(h1_1_, w_[2], b_[2], z1_);
    const S m = z1_.maxCoeff();
    out1_.array() = z1_.array() - (m + std::log((z1_.array() - m).exp().sum()));
    return out1_;
  }

  Matrix<S>& weight(std::size_t l) { return w_[l]; }
  Matrix<S>& bias(std::size_t l) { return b_[l]; }
  Matrix<S>& mask() { return mask_; }
  Matrix<S>& weight_grad(std::size_t l) { return gw_[l]; }
  Matrix<S>& bias_grad(std::size_t l) { return gb_[l]; }
  Matrix<S>& mask_grad() { return gmask_; }

 private:
  std::array<Matrix<S>, 3> w_, b_, gw_, gb_, mw_, vw_, mb_, vb_;
  Matrix<S> mask_, gmask_, mm_, vm_;
  std::int64_t t_ = 0;
  S entropy_ = 0;
  Matrix<S> p_{1, kIn}, logp_{1, kIn}, scale_{1, kIn}, dscale_{1, kIn}, dp_{1, kIn};
  Matrix<S> xm_, a0_, a1_, z_, dz_, da1_, da0_, dxm_;
  Matrix<S> p1_{1, kIn}, xm1_{1, kIn}, h0_1_, h1_1_, z1_, out1_{1, kClasses};
};

// --- the check run once before timing ------------------------------------------------------

/// max |a - b| / max(max |b|, tiny): an error relative to the matrix's own scale.
template <class S>
double rel_err(const Matrix<S>& a, const Matrix<S>& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return INFINITY;
  const double scale = std::max(double(b.cwiseAbs().maxCoeff()), 1e-30);
  return double((a - b).cwiseAbs().maxCoeff()) / scale;
}

struct CheckResult {
  std::string name;
  double loss_err = 0, grad_err = 0, adam_err = 0, tolerance = 0;
  std::string worst;  // the parameter with the largest gradient error
  bool ok() const {
    return loss_err <= tolerance && grad_err <= tolerance && adam_err <= tolerance;
  }
};

/// Both paths from the same parameters on the same batch: the losses, every gradient, and one
/// Adam update from the same gradients must agree to `tolerance` (relative to each matrix).
template <class S>
CheckResult check_paths(Index rows, double tolerance, const char* type) {
  CheckResult r;
  r.name = std::string(type) + "/" + std::to_string(rows);
  r.tolerance = tolerance;
  const Batch<S> batch = make_batch<S>(rows);
  auto tape = std::make_unique<AutodiffStep<S>>();
  HandStep<S> hand(tape->mlp(), tape->mask().value);
  const S la = tape->loss_and_grad(batch.x, batch.targets);
  const S lh = hand.loss_and_grad(batch.x, batch.targets);
  r.loss_err = std::abs(double(la - lh)) / std::max(std::abs(double(lh)), 1e-30);
  auto grad = [&](const std::string& what, const Matrix<S>& a, const Matrix<S>& h) {
    const double e = rel_err(a, h);
    if (!(e <= r.grad_err)) {  // also catches NaN
      r.grad_err = std::isnan(e) ? INFINITY : e;
      r.worst = what;
    }
  };
  const auto& layers = tape->mlp().layers();
  for (std::size_t l = 0; l < 3; ++l) {
    grad(layers[l].weight.name, layers[l].weight.grad, hand.weight_grad(l));
    grad(layers[l].bias.name, layers[l].bias.grad, hand.bias_grad(l));
  }
  grad(tape->mask().name, tape->mask().grad, hand.mask_grad());

  // Adam: two updates from identical gradients, the second from the gradients at the updated
  // parameters (the first update is lr g / (|g| + eps) whatever the betas; the second one depends
  // on the moment recursions). Compared: each parameter's change.
  std::vector<std::pair<const nn::Parameter<S>*, Matrix<S>*>> pairs;
  std::vector<Matrix<S>*> hand_grads;
  for (std::size_t l = 0; l < 3; ++l) {
    pairs.push_back({&layers[l].weight, &hand.weight(l)});
    hand_grads.push_back(&hand.weight_grad(l));
    pairs.push_back({&layers[l].bias, &hand.bias(l)});
    hand_grads.push_back(&hand.bias_grad(l));
  }
  pairs.push_back({&tape->mask(), &hand.mask()});
  hand_grads.push_back(&hand.mask_grad());
  for (int update = 0; update < 2; ++update) {
    if (update == 1) tape->loss_and_grad(batch.x, batch.targets);
    std::vector<Matrix<S>> before_tape, before_hand;
    for (std::size_t k = 0; k < pairs.size(); ++k) {
      *hand_grads[k] = pairs[k].first->grad;
      before_tape.push_back(pairs[k].first->value);
      before_hand.push_back(*pairs[k].second);
    }
    tape->adam_step();
    hand.adam_step();
    for (std::size_t k = 0; k < pairs.size(); ++k) {
      const double e = rel_err(Matrix<S>(pairs[k].first->value - before_tape[k]),
                               Matrix<S>(*pairs[k].second - before_hand[k]));
      r.adam_err = std::max(r.adam_err, std::isnan(e) ? INFINITY : e);
    }
  }
  if (std::isnan(r.loss_err)) r.loss_err = INFINITY;
  return r;
}

// --- benchmarks ----------------------------------------------------------------------------

/// Everything the timed loops touch, built once and kept warm across repetitions.
struct Fixture {
  Batch<float> large = make_batch<float>(kLargeRows);
  Batch<float> small = make_batch<float>(kSmallRows);
  Matrix<float> x1 = small.x.topRows(1);  // the batch-1 input
  std::map<Index, std::unique_ptr<AutodiffStep<float>>> tape;
  std::map<Index, std::unique_ptr<HandStep<float>>> hand;
  std::unique_ptr<AutodiffStep<float>> tape1 = std::make_unique<AutodiffStep<float>>();
  std::unique_ptr<HandStep<float>> hand1;
  Matrix<float> a = Matrix<float>::Random(kGemmM, kGemmK);
  Matrix<float> b = Matrix<float>::Random(kGemmK, kGemmN);
  Matrix<float> c = Matrix<float>::Zero(kGemmM, kGemmN);
  ad::GemmWorkspace<float> ws;

  Fixture() {
    for (Index rows : {kLargeRows, kSmallRows}) {
      tape[rows] = std::make_unique<AutodiffStep<float>>();
      hand[rows] = std::make_unique<HandStep<float>>(tape[rows]->mlp(), tape[rows]->mask().value);
    }
    hand1 = std::make_unique<HandStep<float>>(tape1->mlp(), tape1->mask().value);
  }
  const Batch<float>& batch(Index rows) const { return rows == kLargeRows ? large : small; }
};

template <class Step>
void run_step(benchmark::State& state, Step& step, const Batch<float>& batch) {
  float loss = step.step(batch.x, batch.targets);  // warm: the tape's arena, Eigen's buffers
  for (auto _ : state) {
    loss = step.step(batch.x, batch.targets);
    benchmark::DoNotOptimize(loss);
  }
  if (!std::isfinite(loss)) state.SkipWithError("the loss is not finite");
  state.counters["FLOP/s"] =
      benchmark::Counter(step_flops(batch.x.rows()), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["loss"] = loss;
}

template <class Step>
void run_forward1(benchmark::State& state, Step& step, const Matrix<float>& x1) {
  step.forward1(x1);
  for (auto _ : state) {
    const Matrix<float>& out = step.forward1(x1);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
}

void register_benchmarks(Fixture& f) {
  using benchmark::RegisterBenchmark;
  for (Index rows : {kLargeRows, kSmallRows}) {
    const std::string r = std::to_string(rows);
    RegisterBenchmark(
        ("step/autodiff/" + r).c_str(),
        [&f, rows](benchmark::State& s) { run_step(s, *f.tape[rows], f.batch(rows)); })
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
    RegisterBenchmark(
        ("step/hand/" + r).c_str(),
        [&f, rows](benchmark::State& s) { run_step(s, *f.hand[rows], f.batch(rows)); })
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }
  RegisterBenchmark("forward1/autodiff",
                    [&f](benchmark::State& s) { run_forward1(s, *f.tape1, f.x1); })
      ->Unit(benchmark::kMicrosecond)
      ->UseRealTime();
  RegisterBenchmark("forward1/hand", [&f](benchmark::State& s) { run_forward1(s, *f.hand1, f.x1); })
      ->Unit(benchmark::kMicrosecond)
      ->UseRealTime();

  // Phases, to see where a ratio comes from: the forward pass with the loss (on the tape: the
  // recording; by hand: including dL/dZ), and the optimiser update alone. The backward pass is
  // the step minus these two (the summary prints it).
  for (Index rows : {kLargeRows, kSmallRows}) {
    const std::string r = std::to_string(rows);
    RegisterBenchmark(
        ("phase/forward/autodiff/" + r).c_str(),
        [&f, rows](benchmark::State& s) {
          const Batch<float>& b = f.batch(rows);
          for (auto _ : s)
            benchmark::DoNotOptimize(f.tape[rows]->forward(b.x, b.targets).value()(0, 0));
        })
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
    RegisterBenchmark(("phase/forward/hand/" + r).c_str(),
                      [&f, rows](benchmark::State& s) {
                        const Batch<float>& b = f.batch(rows);
                        for (auto _ : s)
                          benchmark::DoNotOptimize(f.hand[rows]->forward(b.x, b.targets));
                      })
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }
  RegisterBenchmark("phase/adam/nn",
                    [&f](benchmark::State& s) {
                      f.tape1->loss_and_grad(f.small.x, f.small.targets);
                      for (auto _ : s) {
                        f.tape1->adam_step();
                        benchmark::ClobberMemory();
                      }
                    })
      ->Unit(benchmark::kMicrosecond)
      ->UseRealTime();
  RegisterBenchmark("phase/adam/hand",
                    [&f](benchmark::State& s) {
                      f.hand1->loss_and_grad(f.small.x, f.small.targets);
                      for (auto _ : s) {
                        f.hand1->adam_step();
                        benchmark::ClobberMemory();
                      }
                    })
      ->Unit(benchmark::kMicrosecond)
      ->UseRealTime();

  // The gemm peak: Eigen's product (routed to BLAS with APES_USE_BLAS) and the tape's own gemm.
  const auto gemm_counter = [](benchmark::State& s) {
    s.counters["FLOP/s"] =
        benchmark::Counter(gemm_flops(), benchmark::Counter::kIsIterationInvariantRate);
  };
  RegisterBenchmark("sgemm/eigen/3840x512x512",
                    [&f, gemm_counter](benchmark::State& s) {
                      f.c.noalias() = f.a * f.b;
                      for (auto _ : s) {
                        f.c.noalias() = f.a * f.b;
                        benchmark::DoNotOptimize(f.c.data());
                        benchmark::ClobberMemory();
                      }
                      gemm_counter(s);
                    })
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
  RegisterBenchmark("sgemm/ad_gemm/3840x512x512",
                    [&f, gemm_counter](benchmark::State& s) {
                      ad::gemm(f.c, f.a, ad::Trans::No, f.b, ad::Trans::No, 1.0f, false, f.ws);
                      for (auto _ : s) {
                        ad::gemm(f.c, f.a, ad::Trans::No, f.b, ad::Trans::No, 1.0f, false, f.ws);
                        benchmark::DoNotOptimize(f.c.data());
                        benchmark::ClobberMemory();
                      }
                      gemm_counter(s);
                    })
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
}

// --- summary -------------------------------------------------------------------------------

/// Forwards everything to the display reporter chosen by --benchmark_format (owned by the
/// library) and keeps the real time per iteration of every run, to compute the ratios afterwards.
class CollectingReporter : public benchmark::BenchmarkReporter {
 public:
  explicit CollectingReporter(benchmark::BenchmarkReporter* display) : display_(display) {}
  bool ReportContext(const Context& c) override { return display_->ReportContext(c); }
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      if (r.error_occurred) continue;
      const double seconds =
          r.GetAdjustedRealTime() / benchmark::GetTimeUnitMultiplier(r.time_unit);
      const std::string& name = r.run_name.function_name;
      if (r.run_type == Run::RT_Iteration)
        runs_[name].push_back(seconds);
      else if (r.aggregate_name == "median")
        median_[name] = Time{seconds, std::size_t(r.repetitions)};
    }
    display_->ReportRuns(runs);
  }
  void Finalize() override { display_->Finalize(); }
  bool console() const { return dynamic_cast<benchmark::ConsoleReporter*>(display_) != nullptr; }

  struct Time {
    double seconds;
    std::size_t repetitions;
  };
  /// The names of the benchmarks that reported.
  std::vector<std::string> names() const {
    std::vector<std::string> out;
    for (const auto& [name, v] : runs_) out.push_back(name);
    for (const auto& [name, v] : median_)
      if (!runs_.count(name)) out.push_back(name);
    return out;
  }
  /// The median real time per iteration over the repetitions of benchmark `name`.
  std::optional<Time> time(const std::string& name) const {
    if (auto it = runs_.find(name); it != runs_.end() && !it->second.empty()) {
      std::vector<double> v = it->second;
      std::sort(v.begin(), v.end());
      const std::size_t n = v.size();
      return Time{n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]), n};
    }
    if (auto it = median_.find(name); it != median_.end()) return it->second;
    return std::nullopt;
  }

 private:
  benchmark::BenchmarkReporter* display_;
  std::map<std::string, std::vector<double>> runs_;
  std::map<std::string, Time> median_;
};

nlohmann::json summarise(const CollectingReporter& rep, std::ostream& out) {
  nlohmann::json j;
  char line[256];
  auto t = [&](const std::string& name) { return rep.time(name); };
  std::size_t reps = 0;
  for (const std::string& n : rep.names())
    if (auto x = t(n)) reps = std::max(reps, x->repetitions);
  out << "\n== bench_autodiff summary (real time, median of " << reps
      << " repetition(s), one run) ==\n";
  out << "  step at rows      autodiff ms     hand ms   ratio  target  GFLOP/s ad  GFLOP/s hand\n";
  bool all_met = true, any = false;
  for (auto [rows, target] : {std::pair{kLargeRows, 1.10}, std::pair{kSmallRows, 1.25}}) {
    const std::string r = std::to_string(rows);
    const auto a = t("step/autodiff/" + r), h = t("step/hand/" + r);
    if (!a || !h) {
      out << "  " << r << ": not run\n";
      continue;
    }
    any = true;
    const double ratio = a->seconds / h->seconds;
    const bool met = ratio <= target;
    all_met = all_met && met;
    const double flops = step_flops(rows);
    std::snprintf(line, sizeof line, "  %12s %14.3f %11.3f %7.3f  <=%.2f %11.1f %13.1f  %s\n",
                  r.c_str(), a->seconds * 1e3, h->seconds * 1e3, ratio, target,
                  flops / a->seconds * 1e-9, flops / h->seconds * 1e-9, met ? "met" : "MISSED");
    out << line;
    j["step"][r] = {{"autodiff_ms", a->seconds * 1e3},
                    {"hand_ms", h->seconds * 1e3},
                    {"ratio", ratio},
                    {"target", target},
                    {"met", met},
                    {"gflops_autodiff", flops / a->seconds * 1e-9},
                    {"gflops_hand", flops / h->seconds * 1e-9}};
  }
  if (auto a = t("forward1/autodiff"), h = t("forward1/hand"); a && h) {
    std::snprintf(line, sizeof line,
                  "  batch-1 forward (no tape): autodiff %.2f us, hand %.2f us, ratio %.3f\n",
                  a->seconds * 1e6, h->seconds * 1e6, a->seconds / h->seconds);
    out << line;
    j["forward1"] = {{"autodiff_us", a->seconds * 1e6},
                     {"hand_us", h->seconds * 1e6},
                     {"ratio", a->seconds / h->seconds}};
  }
  for (const char* g : {"eigen", "ad_gemm"}) {
    if (auto x = t(std::string("sgemm/") + g + "/3840x512x512")) {
      std::snprintf(line, sizeof line, "  sgemm 3840x512x512 (%s): %.3f ms = %.1f GFLOP/s\n", g,
                    x->seconds * 1e3, gemm_flops() / x->seconds * 1e-9);
      out << line;
      j["sgemm"][g] = {{"ms", x->seconds * 1e3}, {"gflops", gemm_flops() / x->seconds * 1e-9}};
    }
  }
  if (auto aa = t("phase/adam/nn"), ah = t("phase/adam/hand"); aa && ah) {
    out << "  where the time goes (ms)    rows   autodiff       hand       diff\n";
    for (Index rows : {kLargeRows, kSmallRows}) {
      const std::string r = std::to_string(rows);
      const auto a = t("step/autodiff/" + r), h = t("step/hand/" + r);
      const auto fa = t("phase/forward/autodiff/" + r), fh = t("phase/forward/hand/" + r);
      if (!a || !h || !fa || !fh) continue;
      const double ba = a->seconds - fa->seconds - aa->seconds;
      const double bh = h->seconds - fh->seconds - ah->seconds;
      auto row = [&](const char* what, double x, double y) {
        std::snprintf(line, sizeof line, "  %-24s %7s %10.3f %10.3f %+10.3f\n", what, r.c_str(),
                      x * 1e3, y * 1e3, (x - y) * 1e3);
        out << line;
      };
      row("forward + loss", fa->seconds, fh->seconds);
      row("backward (step - rest)", ba, bh);
      row("Adam", aa->seconds, ah->seconds);
      j["phases"][r] = {{"forward_ms", {fa->seconds * 1e3, fh->seconds * 1e3}},
                        {"backward_ms", {ba * 1e3, bh * 1e3}},
                        {"adam_ms", {aa->seconds * 1e3, ah->seconds * 1e3}}};
    }
  }
  if (auto peak = t("sgemm/eigen/3840x512x512")) {
    for (Index rows : {kLargeRows, kSmallRows}) {
      const std::string r = std::to_string(rows);
      const auto a = t("step/autodiff/" + r), h = t("step/hand/" + r);
      if (!a || !h) continue;
      const double pk = gemm_flops() / peak->seconds;
      std::snprintf(line, sizeof line,
                    "  step %s rows: autodiff at %.0f%%, hand at %.0f%% of the sgemm peak\n",
                    r.c_str(), 100 * step_flops(rows) / a->seconds / pk,
                    100 * step_flops(rows) / h->seconds / pk);
      out << line;
    }
  }
  if (any) out << (all_met ? "  ratio targets met\n" : "  RATIO TARGET MISSED\n");
  out.flush();
  j["repetitions"] = reps;
  j["targets_met"] = any && all_met;
  return j;
}

std::string blas_mode() {
#ifdef EIGEN_USE_BLAS
  return "EIGEN_USE_BLAS (products routed to the linked BLAS)";
#else
  return "Eigen's own gemm";
#endif
}

}  // namespace

int main(int argc, char** argv) {
  // Our one flag, removed before Google Benchmark parses the rest.
  std::string summary_out;
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    constexpr const char* flag = "--summary_out=";
    if (std::strncmp(argv[i], flag, std::strlen(flag)) == 0)
      summary_out = argv[i] + std::strlen(flag);
    else
      argv[kept++] = argv[i];
  }
  argc = kept;
  benchmark::Initialize(&argc, argv, [] {
    benchmark::PrintDefaultHelp();
    std::fprintf(stdout, "          [--summary_out=<file>]  (the ratio summary as JSON)\n");
  });
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;

  // Check, once and untimed, that both paths compute the same step.
  std::vector<CheckResult> checks = {check_paths<double>(kSmallRows, 1e-9, "double"),
                                     check_paths<double>(kLargeRows, 1e-9, "double"),
                                     check_paths<float>(kSmallRows, 2e-3, "float"),
                                     check_paths<float>(kLargeRows, 2e-3, "float")};
  bool ok = true;
  for (const CheckResult& c : checks) {
    char msg[320];
    std::snprintf(msg, sizeof msg,
                  "check %-12s loss rel err %.2e, max grad rel err %.2e (%s), Adam update rel err "
                  "%.2e, tolerance %.0e: %s\n",
                  c.name.c_str(), c.loss_err, c.grad_err, c.worst.c_str(), c.adam_err, c.tolerance,
                  c.ok() ? "ok" : "FAILED");
    std::cerr << msg;
    std::ostringstream v;
    v << "loss " << c.loss_err << ", grad " << c.grad_err << ", adam " << c.adam_err;
    benchmark::AddCustomContext("check " + c.name, v.str());
    ok = ok && c.ok();
  }
  if (!ok) {
    std::cerr << "bench_autodiff: ABORTING: the autodiff step and the hand-written step disagree; "
                 "the timings would compare different computations.\n";
    return 2;
  }
  benchmark::AddCustomContext("gemm", blas_mode());
  benchmark::AddCustomContext("eigen_threads", std::to_string(Eigen::nbThreads()));
  const char* coretype = std::getenv("OPENBLAS_CORETYPE");
  benchmark::AddCustomContext("OPENBLAS_CORETYPE", coretype ? coretype : "(unset)");

  Fixture fixture;
  register_benchmarks(fixture);
  CollectingReporter reporter(benchmark::CreateDefaultDisplayReporter());
  benchmark::RunSpecifiedBenchmarks(&reporter);
  nlohmann::json summary = summarise(reporter, reporter.console() ? std::cout : std::cerr);
  summary["gemm"] = blas_mode();
  summary["eigen_threads"] = Eigen::nbThreads();
  if (!summary_out.empty()) {
    std::ofstream f(summary_out);
    f << summary.dump(2) << "\n";
    if (!f) {
      std::cerr << "bench_autodiff: cannot write " << summary_out << "\n";
      return 1;
    }
  }
  benchmark::Shutdown();
  return 0;
}
