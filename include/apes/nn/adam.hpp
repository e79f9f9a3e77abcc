// apes::nn::Adam: bias-corrected Adam (Kingma & Ba 2015), as PyTorch's torch.optim.Adam computes
// it:
//   t <- t + 1;  g <- grad (+ wd * p when weight decay is coupled, PyTorch's Adam)
//   m <- b1 m + (1 - b1) g;  v <- b2 v + (1 - b2) g^2
//   p <- p - lr * (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps)
// With decoupled weight decay (AdamW) p <- p (1 - lr wd) comes first and g is the plain gradient.
// The paper trains every module with Adam at 3e-4 (appendix, "Full Training Setup").
//
// The optimiser holds one moment pair per parameter in the order of the list given to step();
// every later call must pass a list of the same length and shapes (checked).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "apes/autodiff/gemm.hpp"
#include "apes/autodiff/gemm_kernel.hpp"
#include "apes/core/error.hpp"
#include "apes/core/math.hpp"
#include "apes/core/types.hpp"
#include "apes/nn/parameter.hpp"

namespace apes::nn {

struct AdamConfig {
  double lr = 3e-4;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
  double weight_decay = 0;              ///< off by default
  bool decoupled_weight_decay = false;  ///< false: L2 added to the gradient; true: AdamW
};

namespace detail {

/// One step's constants, as Adam::run_chunks uses them.
struct AdamScalars {
  float b1, c1, b2, c2, step_size, inv_sqrt_bc2, eps, wd, decay;
};

/// Adam's update of one float, in explicit operations: with d = decay, wd, c1 = 1 - b1,
/// c2 = 1 - b2, inv = 1 / sqrt(1 - b2^t), step = lr / (1 - b1^t),
///   w <- w d (decoupled);  g <- fma(wd, w, g) (coupled);
///   m <- fma(c1, g, b1 m);  v <- fma(c2, g g, b2 v);  w <- w - (step m) / fma(sqrt(v), inv, eps).
/// These are the fused multiply-adds GCC made of the Eigen expressions run_chunks used before
/// (GCC contracts a * b + c * d into fma(c, d, a * b)), so the bits are those runs'; written out,
/// they no longer depend on what the optimiser contracts.
inline void adam_scalar(float& w, float g, float& m, float& v, const AdamScalars& s, bool coupled,
                        bool decoupled) {
  if (decoupled) w *= s.decay;
  if (coupled) g = std::fma(s.wd, w, g);
  m = std::fma(s.c1, g, s.b1 * m);
  v = std::fma(s.c2, g * g, s.b2 * v);
  w = w - (s.step_size * m) / std::fma(std::sqrt(v), s.inv_sqrt_bc2, s.eps);
}

#ifdef APES_AD_OWN_GEMM
namespace adam_avx2 {
using Lanes = ad::detail::Lanes8;
#include "apes/nn/adam_lanes-inl.hpp"
}  // namespace adam_avx2

APES_AVX512_BEGIN
namespace adam_avx512 {
using Lanes = ad::detail::avx512::Lanes;
#include "apes/nn/adam_lanes-inl.hpp"
}  // namespace adam_avx512
APES_AVX512_END
#endif

/// Adam's update of n floats: 16 lanes where the products run at AVX-512 (ad::gemm_kernel()),
/// 8 lanes, then one by one, every scalar by adam_scalar's operations.
inline void adam_floats(float* w, const float* g, float* m, float* v, Index n, const AdamScalars& s,
                        bool coupled, bool decoupled) {
  Index i = 0;
#ifdef APES_AD_OWN_GEMM
  if (ad::gemm_kernel() == ad::GemmKernel::avx512)
    i = adam_avx512::update(w, g, m, v, n, s, coupled, decoupled);
  i += adam_avx2::update(w + i, g + i, m + i, v + i, n - i, s, coupled, decoupled);
#endif
  for (; i < n; ++i) adam_scalar(w[i], g[i], m[i], v[i], s, coupled, decoupled);
}

}  // namespace detail

template <class S>
class Adam {
 public:
  explicit Adam(AdamConfig config = {}) : config_(config) {
    check(config_.lr >= 0, "Adam: lr must be non-negative");
    check(config_.beta1 >= 0 && config_.beta1 < 1, "Adam: beta1 must lie in [0, 1)");
    check(config_.beta2 >= 0 && config_.beta2 < 1, "Adam: beta2 must lie in [0, 1)");
    check(config_.eps > 0, "Adam: eps must be positive");
    check(config_.weight_decay >= 0, "Adam: weight_decay must be non-negative");
  }

  const AdamConfig& config() const { return config_; }
  /// Changes the learning rate (for schedules); the moments are kept.
  void set_lr(double lr) {
    check(lr >= 0, "Adam: lr must be non-negative");
    config_.lr = lr;
  }
  std::int64_t steps() const { return t_; }
  const std::vector<Matrix<S>>& first_moments() const { return m_; }
  const std::vector<Matrix<S>>& second_moments() const { return v_; }
  /// Forgets the moments and the step count.
  void reset() {
    m_.clear();
    v_.clear();
    t_ = 0;
  }
  /// Puts back a state read from steps(), first_moments() and second_moments() (checkpoints):
  /// the next step() continues exactly as the saved optimiser would have. An optimiser that has
  /// not stepped yet has steps 0 and no moments.
  void restore(std::int64_t steps, std::vector<Matrix<S>> m, std::vector<Matrix<S>> v) {
    check(steps >= 0, "Adam::restore: the step count must be non-negative");
    check(m.size() == v.size(), "Adam::restore: one second moment per first moment");
    check((steps == 0) == m.empty(), "Adam::restore: moments exist exactly after the first step");
    for (std::size_t i = 0; i < m.size(); ++i)
      check(m[i].rows() == v[i].rows() && m[i].cols() == v[i].cols(),
            "Adam::restore: a first and a second moment differ in shape");
    m_ = std::move(m);
    v_ = std::move(v);
    t_ = steps;
  }

  /// One update of every parameter from its current gradient (gradients are left as they are).
  template <class R>
  requires MutableParameterRange<R>
  void step(R&& params) {
    prepare(params);
    run_chunks(0, chunks_);
  }
  /// The same update, with the chunks split over `ws`'s helper threads when Eigen::nbThreads()
  /// is above 1 and the parameters hold at least kParallelMin scalars (a tape's workspace:
  /// Tape::gemm_workspace(), whose helpers are idle between products). Each chunk is computed
  /// by the same code whichever thread runs it, so the result is the one-thread result, bit for
  /// bit.
  template <class R>
  requires MutableParameterRange<R>
  void step(R&& params, ad::GemmWorkspace<S>& ws) {
    prepare(params);
    const int threads = Eigen::nbThreads();
    if (threads <= 1 || scalars_ < kParallelMin) {
      run_chunks(0, chunks_);
      return;
    }
    auto panel = [](void* ctx, int t) {
      Adam& self = *static_cast<Adam*>(ctx);
      const Index per = (self.chunks_ + self.panels_ - 1) / self.panels_;
      self.run_chunks(std::min(self.chunks_, per * t), std::min(self.chunks_, per * (t + 1)));
    };
    panels_ = threads;
    ws.pool(threads - 1).run(panel, this, threads);
  }

  /// Scalars at or above which step(params, ws) splits the work over threads.
  static constexpr Index kParallelMin = Index(1) << 16;

 private:
  using Array = Eigen::Array<S, Eigen::Dynamic, 1>;
  static constexpr Index kChunk = 512;  // scalars per chunk: 4 arrays x 2 KiB (float) in L1

  /// One parameter's arrays, and the index of its first chunk among all parameters' chunks.
  struct Slice {
    S* w;
    const S* g;
    S* m;
    S* v;
    Index size, first_chunk;
  };

  /// Checks the list, counts the step and lays out the chunks of this step's parameters.
  template <class R>
  void prepare(R& params) {
    init_state(params);
    ++t_;
    const double bc1 = 1.0 - math::pow_int(config_.beta1, static_cast<unsigned long long>(t_));
    const double bc2 = 1.0 - math::pow_int(config_.beta2, static_cast<unsigned long long>(t_));
    b1_ = static_cast<S>(config_.beta1);
    b2_ = static_cast<S>(config_.beta2);
    step_size_ = static_cast<S>(config_.lr / bc1);
    inv_sqrt_bc2_ = static_cast<S>(1.0 / std::sqrt(bc2));
    eps_ = static_cast<S>(config_.eps);
    wd_ = static_cast<S>(config_.weight_decay);
    decay_ = static_cast<S>(1.0 - config_.lr * config_.weight_decay);
    slices_.clear();  // keeps its capacity: no allocation after the first step
    chunks_ = 0;
    scalars_ = 0;
    std::size_t i = 0;
    for (auto* p : params) {
      const Index size = p->value.size();
      slices_.push_back(
          {p->value.data(), p->grad.data(), m_[i].data(), v_[i].data(), size, chunks_});
      ++i;
      chunks_ += (size + kChunk - 1) / kChunk;
      scalars_ += size;
    }
  }

  /// Updates chunks [lo, hi) of the laid-out parameters. Floats take one pass of explicit
  /// operations (detail::adam_floats), whose bits do not depend on the lane a scalar falls in.
  /// Other types take Eigen's three passes chunk by chunk, so each chunk of the four arrays is
  /// still in L1 for the next pass (a 512 x 512 layer's are 4 MiB together, more than L2); a
  /// chunk starts at a multiple of 16 scalars of an aligned array, so every element is computed
  /// by the same (packet or scalar) code as in one pass over the whole array: the same bits.
  void run_chunks(Index lo, Index hi) {
    const bool coupled = config_.weight_decay > 0 && !config_.decoupled_weight_decay;
    const bool decoupled = config_.weight_decay > 0 && config_.decoupled_weight_decay;
    [[maybe_unused]] const detail::AdamScalars scalars{
        float(b1_),           float(S(1) - b1_), float(b2_), float(S(1) - b2_), float(step_size_),
        float(inv_sqrt_bc2_), float(eps_),       float(wd_), float(decay_)};
    for (const Slice& sl : slices_) {
      const Index n = (sl.size + kChunk - 1) / kChunk;
      const Index from = std::max(lo, sl.first_chunk), to = std::min(hi, sl.first_chunk + n);
      for (Index c = from; c < to; ++c) {
        const Index k = (c - sl.first_chunk) * kChunk;
        const Index len = std::min(kChunk, sl.size - k);
        if constexpr (std::is_same_v<S, float>) {
          detail::adam_floats(sl.w + k, sl.g + k, sl.m + k, sl.v + k, len, scalars, coupled,
                              decoupled);
        } else {
          Eigen::Map<Array> wk(sl.w + k, len), mk(sl.m + k, len), vk(sl.v + k, len);
          const Eigen::Map<const Array> gk(sl.g + k, len);
          if (decoupled) wk *= decay_;
          if (coupled) {
            const auto gd = gk + wd_ * wk;
            mk = b1_ * mk + (S(1) - b1_) * gd;
            vk = b2_ * vk + (S(1) - b2_) * gd.square();
          } else {
            mk = b1_ * mk + (S(1) - b1_) * gk;
            vk = b2_ * vk + (S(1) - b2_) * gk.square();
          }
          wk -= step_size_ * mk / (math::sqrt(vk) * inv_sqrt_bc2_ + eps_);
        }
      }
    }
  }

  template <class R>
  void init_state(const R& params) {
    if (m_.empty()) {
      for (const auto* p : params) {
        if (p->value.rows() != p->grad.rows() || p->value.cols() != p->grad.cols())
          throw Error("Adam: parameter '" + p->name + "' has a gradient of another shape");
        m_.push_back(Matrix<S>::Zero(p->rows(), p->cols()));
        v_.push_back(Matrix<S>::Zero(p->rows(), p->cols()));
      }
      return;
    }
    std::size_t i = 0;
    for (const auto* p : params) {
      check(i < m_.size(), "Adam: step() got more parameters than on its first call");
      if (m_[i].rows() != p->rows() || m_[i].cols() != p->cols() || p->grad.rows() != p->rows() ||
          p->grad.cols() != p->cols())
        throw Error("Adam: parameter '" + p->name + "' changed shape since the first step");
      ++i;
    }
    check(i == m_.size(), "Adam: step() got fewer parameters than on its first call");
  }

  AdamConfig config_;
  std::vector<Matrix<S>> m_, v_;
  std::int64_t t_ = 0;
  // This step's layout and constants (prepare()), read by the chunks' threads.
  std::vector<Slice> slices_;
  Index chunks_ = 0, scalars_ = 0;
  int panels_ = 1;
  S b1_{}, b2_{}, step_size_{}, inv_sqrt_bc2_{}, eps_{}, wd_{}, decay_{};
};

}  // namespace apes::nn
