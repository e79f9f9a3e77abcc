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
#include <utility>
#include <vector>

#include "apes/core/error.hpp"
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
    init_state(params);
    ++t_;
    const double bc1 = 1.0 - std::pow(config_.beta1, static_cast<double>(t_));
    const double bc2 = 1.0 - std::pow(config_.beta2, static_cast<double>(t_));
    const S b1 = static_cast<S>(config_.beta1), b2 = static_cast<S>(config_.beta2);
    const S step_size = static_cast<S>(config_.lr / bc1);
    const S inv_sqrt_bc2 = static_cast<S>(1.0 / std::sqrt(bc2));
    const S eps = static_cast<S>(config_.eps);
    const S wd = static_cast<S>(config_.weight_decay);
    const S decay = static_cast<S>(1.0 - config_.lr * config_.weight_decay);
    std::size_t i = 0;
    for (auto* p : params) {
      S* w = p->value.data();
      const S* g = p->grad.data();
      S* m = m_[i].data();
      S* v = v_[i].data();
      ++i;
      // Chunk by chunk, so each chunk of the four arrays is still in L1 for the next of the
      // three passes (a 512 x 512 layer's are 4 MiB together, more than L2). A chunk starts at a
      // multiple of 16 scalars of an aligned array, so every element is computed by the same
      // (packet or scalar) code as in one pass over the whole array: the same bits.
      const Index size = p->value.size();
      for (Index k = 0; k < size; k += kChunk) {
        const Index len = std::min(kChunk, size - k);
        Eigen::Map<Array> wk(w + k, len), mk(m + k, len), vk(v + k, len);
        const Eigen::Map<const Array> gk(g + k, len);
        if (config_.weight_decay > 0 && config_.decoupled_weight_decay) wk *= decay;
        if (config_.weight_decay > 0 && !config_.decoupled_weight_decay) {
          const auto gd = gk + wd * wk;
          mk = b1 * mk + (S(1) - b1) * gd;
          vk = b2 * vk + (S(1) - b2) * gd.square();
        } else {
          mk = b1 * mk + (S(1) - b1) * gk;
          vk = b2 * vk + (S(1) - b2) * gk.square();
        }
        wk -= step_size * mk / (vk.sqrt() * inv_sqrt_bc2 + eps);
      }
    }
  }

 private:
  using Array = Eigen::Array<S, Eigen::Dynamic, 1>;
  static constexpr Index kChunk = 512;  // scalars per chunk: 4 arrays x 2 KiB (float) in L1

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
};

}  // namespace apes::nn
