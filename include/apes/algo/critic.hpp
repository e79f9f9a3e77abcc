// apes::algo::DoubleCritic: the stage-2 critic (appendix A.3, "Critic Learning"): two online Q
// networks Q_1, Q_2 on [input, action] (nn::Mlp, scalar output), two target networks Q'_1, Q'_2
// tracking them by Polyak averaging with rate tau (the paper's "Q update rate"; softlearning's
// 5e-3), and a regression of both online networks on a shared target: the element-wise minimum of
// the targets computed with each target network (clipped double Q, Fujimoto et al. 2018), either
// Retrace targets over whole episodes (retrace.hpp; double_retrace_targets below) or one-step TD
// targets. The loss is sum_i masked_mean((Q_i - y)^2) / 2, so padded steps of an episode batch
// drop out.
//
// Rows are samples: a B x T episode batch is flattened row-major (episode b, step t is row
// b T + t, as data::Batch lays it out). The critic owns its tape and buffers; after the first
// update of a given batch size an update allocates nothing.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "apes/algo/retrace.hpp"
#include "apes/autodiff.hpp"
#include "apes/core/error.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/nn/adam.hpp"
#include "apes/nn/clip.hpp"
#include "apes/nn/mlp.hpp"
#include "apes/nn/polyak.hpp"

namespace apes::algo {

struct CriticConfig {
  std::vector<Index> hidden = {512, 512};  // appendix D: the feedforward module (512, 512)
  double lr = 3e-4;                        // appendix D.3: Q learning rate
  double tau = 5e-3;                       // the Q update rate (Polyak)
  double grad_clip = 0;                    // global gradient-norm clip of both critics, 0 = off
};

template <class S>
class DoubleCritic {
 public:
  DoubleCritic() = default;
  // The optimiser's parameter lists point into the networks: no copies, no moves.
  DoubleCritic(const DoubleCritic&) = delete;
  DoubleCritic& operator=(const DoubleCritic&) = delete;
  DoubleCritic(Index input_dim, Index action_dim, CriticConfig config, Rng& rng)
      : config_(std::move(config)),
        input_dim_(input_dim),
        action_dim_(action_dim),
        opt_(nn::AdamConfig{.lr = config_.lr}) {
    check(input_dim > 0 && action_dim > 0, "DoubleCritic: sizes must be positive");
    check(config_.tau >= 0 && config_.tau <= 1, "DoubleCritic: tau must lie in [0, 1]");
    const nn::MlpConfig mc{.in = input_dim + action_dim, .hidden = config_.hidden, .out = 1};
    for (std::size_t i = 0; i < 2; ++i) {
      online_[i] = nn::Mlp<S>(mc, rng, "critic" + std::to_string(i + 1));
      target_[i] = nn::Mlp<S>(mc, rng, "target" + std::to_string(i + 1));
      nn::hard_update(target_[i].parameters(), online_[i].parameters());
    }
    for (auto& net : online_)
      for (auto* p : net.parameters()) params_.push_back(p);
    for (std::size_t i = 0; i < 2; ++i) {
      online_params_[i] = online_[i].parameters();
      target_params_[i] = target_[i].parameters();
    }
  }

  const CriticConfig& config() const { return config_; }
  Index input_dim() const { return input_dim_; }
  Index action_dim() const { return action_dim_; }
  nn::Mlp<S>& online(std::size_t i) { return online_[i]; }
  nn::Mlp<S>& target(std::size_t i) { return target_[i]; }
  /// Both online networks' parameters (the optimiser's list).
  const nn::ParameterList<S>& parameters() const { return params_; }
  /// The online networks' optimiser (its state goes into training checkpoints).
  nn::Adam<S>& optimizer() { return opt_; }
  /// The global gradient norm of the last update() (before clipping).
  double last_grad_norm() const { return grad_norm_; }

  /// Online Q_1, Q_2 (n x 1 each) on `tape` for xa = [input, action] (n x (input + action)).
  /// Gradients reach the critic's parameters and xa; the caller zeroes parameter gradients.
  std::array<ad::Var<S>, 2> q(ad::Tape<S>& tape, ad::Var<S> xa) {
    return {online_[0].forward(tape, xa), online_[1].forward(tape, xa)};
  }

  /// Online Q_1, Q_2 (n x 1 each) with the critic's parameters held fixed: the parameters enter
  /// the tape as views (no copy, no gradient), so only xa receives a gradient. This is the actor
  /// update's path: it skips the critics' weight gradients, which the actor step never uses.
  std::array<ad::Var<S>, 2> q_fixed(ad::Tape<S>& tape, ad::Var<S> xa) {
    return {fixed_forward(tape, online_[0], xa), fixed_forward(tape, online_[1], xa)};
  }

  /// Target Q'_1, Q'_2 (n x 1 each) for xa = [input, action], tape-free; the results live in
  /// the critic's buffers until the next call.
  std::array<const Matrix<S>*, 2> target_q(const Matrix<S>& xa) {
    check(xa.cols() == input_dim_ + action_dim_, "DoubleCritic::target_q: xa has the wrong width");
    return {&target_[0].forward(xa, ws_[0]), &target_[1].forward(xa, ws_[1])};
  }
  /// min(Q'_1, Q'_2) (n x 1) into out.
  void target_min(const Matrix<S>& xa, Matrix<S>& out) {
    const auto q = target_q(xa);
    out = q[0]->cwiseMin(*q[1]);
  }

  /// Q_1 and Q_2 (online or target networks, tape-free) at one input x (n x input_dim) and Z
  /// actions a_z (each n x action_dim): out[i] is n x Z with column z = Q_i(x, a_z). The first
  /// layer's input part is computed once for all z ([x, a] W_1 = x W_1x + a W_1a), which makes
  /// the values of the K latents' actions (stage 2's V(x) and policy objective) about twice as
  /// cheap as K full forward passes.
  void latent_q(bool target, const Matrix<S>& x, std::span<const Matrix<S>> actions,
                std::array<Matrix<S>, 2>& out) {
    check(x.cols() == input_dim_, "DoubleCritic::latent_q: x has the wrong width");
    const Index n = x.rows(), Z = static_cast<Index>(actions.size());
    for (std::size_t i = 0; i < 2; ++i) {
      const nn::Mlp<S>& net = target ? target_[i] : online_[i];
      const auto layers = net.layers();
      const Matrix<S>& w1 = layers[0].weight.value;
      // The rows of W_1 that multiply x, then those that multiply a (rows of a row-major matrix:
      // views, no copy). Products go through ad::gemm, whose bits depend on the shape alone.
      const Eigen::Map<const Matrix<S>> w1x(w1.data(), input_dim_, w1.cols());
      const Eigen::Map<const Matrix<S>> w1a(w1.data() + input_dim_ * w1.cols(), action_dim_,
                                            w1.cols());
      ad::gemm(hx_, x, ad::Trans::No, w1x, ad::Trans::No, S(1), false, gemm_ws_);
      hx_.rowwise() += layers[0].bias.value.row(0);
      out[i].resize(n, Z);
      for (Index z = 0; z < Z; ++z) {
        const Matrix<S>& a = actions[static_cast<std::size_t>(z)];
        check(a.rows() == n && a.cols() == action_dim_,
              "DoubleCritic::latent_q: an action matrix has the wrong shape");
        h_ = hx_;
        ad::gemm(h_, a, ad::Trans::No, w1a, ad::Trans::No, S(1), true, gemm_ws_);
        nn::activate_inplace(layers.size() == 1 ? net.config().output : net.config().activation,
                             h_);
        for (std::size_t l = 1; l < layers.size(); ++l) {
          ad::gemm(h2_, h_, ad::Trans::No, layers[l].weight.value, ad::Trans::No, S(1), false,
                   gemm_ws_);
          nn::add_bias_activate(
              l + 1 == layers.size() ? net.config().output : net.config().activation, h2_,
              layers[l].bias.value);
          std::swap(h_, h2_);
        }
        out[i].col(z) = h_.col(0);
      }
    }
  }

  /// One Adam step of both online critics towards y with the validity mask (y and mask hold
  /// one entry per row of xa, in any shape with xa.rows() entries, read row-major). Returns the
  /// loss sum_i masked_mean((Q_i - y)^2) / 2 before the step. Targets are not moved; call
  /// update_targets() afterwards. A non-finite loss or gradient norm (last_grad_norm()) skips
  /// the step, so the caller can stop with the networks as they were.
  S update(const Matrix<S>& xa, const Matrix<S>& y, const Matrix<S>& mask) {
    check(xa.cols() == input_dim_ + action_dim_, "DoubleCritic::update: xa has the wrong width");
    check(y.size() == xa.rows() && mask.size() == xa.rows(),
          "DoubleCritic::update: y and mask need one entry per row of xa");
    y_ = Eigen::Map<const Matrix<S>>(y.data(), xa.rows(), 1);
    mask_ = Eigen::Map<const Matrix<S>>(mask.data(), xa.rows(), 1);
    tape_.clear();
    nn::zero_grad(params_);
    const auto x = tape_.constant(xa);
    const auto target = tape_.constant(y_);
    const auto q = this->q(tape_, x);
    const auto loss = (ad::masked_mean(ad::square(q[0] - target), mask_) +
                       ad::masked_mean(ad::square(q[1] - target), mask_)) *
                      S(0.5);
    tape_.backward(loss);
    const S value = loss.value()(0, 0);
    grad_norm_ = config_.grad_clip > 0 ? nn::clip_grad_norm(params_, config_.grad_clip)
                                       : nn::grad_norm(params_);
    if (std::isfinite(value) && std::isfinite(grad_norm_)) opt_.step(params_, tape_.gemm_workspace());
    return value;
  }

  /// Q'_i <- (1 - tau) Q'_i + tau Q_i.
  void update_targets() {
    for (std::size_t i = 0; i < 2; ++i)
      nn::polyak_update(target_params_[i], online_params_[i], config_.tau);
  }

 private:
  static ad::Var<S> fixed_forward(ad::Tape<S>& tape, const nn::Mlp<S>& net, ad::Var<S> x) {
    const auto layers = net.layers();
    for (std::size_t l = 0; l < layers.size(); ++l) {
      const auto w = tape.var(tape.push_view(layers[l].weight.value));
      const auto b = tape.var(tape.push_view(layers[l].bias.value));
      x = nn::affine_activate(
          l + 1 == layers.size() ? net.config().output : net.config().activation, x, w, b);
    }
    return x;
  }

  CriticConfig config_;
  Index input_dim_ = 0, action_dim_ = 0;
  std::array<nn::Mlp<S>, 2> online_, target_;
  nn::ParameterList<S> params_;
  std::array<nn::ParameterList<S>, 2> online_params_, target_params_;  // kept: no per-step vectors
  nn::Adam<S> opt_;
  ad::Tape<S> tape_;
  std::array<nn::MlpWorkspace<S>, 2> ws_;
  ad::GemmWorkspace<S> gemm_ws_;  // latent_q's products
  Matrix<S> y_, mask_, hx_, h_, h2_;
  double grad_norm_ = 0;
};

/// The double-Q Retrace target: the element-wise minimum of the Retrace targets computed with
/// each target critic's values (in1 and in2 share rewards, ratios, lengths and ends).
template <class S>
void double_retrace_targets(const RetraceInputs<S>& in1, const RetraceInputs<S>& in2, double gamma,
                            double lambda, Matrix<S>& out, Matrix<S>& scratch, Matrix<S>& c) {
  retrace_targets(in1, gamma, lambda, out, c);
  retrace_targets(in2, gamma, lambda, scratch, c);
  out = out.cwiseMin(scratch);
}

}  // namespace apes::algo
