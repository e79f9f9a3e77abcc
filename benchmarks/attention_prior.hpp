// The workload of bench_attention_prior and of its libtorch twin (benchmarks/libtorch/): one
// training step of APES's attention prior pi^H_0 exactly as stage 1 trains it (issue 8,
// sections 1 and 2).
//
// What stage 1 does for the prior of method `apes` (algo/stage1.hpp, prior_loss and prior_step;
// methods/priors.hpp; policy/modules.hpp; igf/mask.hpp), at the paper's sizes:
//
//   x      = x_{t-20:t} on CorridorMaze<>, igf::History<20>: 140 values per row (see kIn)
//   x'     = x ⊙ exp(l - max_j l_j)               the learnt soft mask (igf::Mask, 1 x 140 logits)
//   l0     = MLP(x'): 140 -> 512 -> 512 -> 10, ReLU hidden, linear output (appendix D)
//   kl_i   = sum_z p_iz (log p_iz - log softmax(l0)_iz),  p = softmax(pi's logits), a constant
//   loss   = beta_0 * sum_i valid_i kl_i / sum_i valid_i + alpha_m * H(softmax(l))
//   Adam (3e-4) on the network, a second Adam (mask_lr, paper 3e-4) on the mask's logits
//
// "Without the mask" is the prior of `apes-h20` (igf::History<20>, no mask, no entropy term):
// the same network on the raw input. The loss is the library's (algo::PriorDistillation, the type
// stage 1 uses), not a copy of it. A batch is 128 whole episodes of at most 30 steps (rows
// past an episode's 24 steps are padding: valid = 0, as data::Batch pads them), 3,840 rows; the
// small case is 128 rows. The tape-free batch-1 forward is HighLevelNet::forward(x, workspace),
// the path a rollout takes. The apes step below uses the library's own types (PriorNet,
// HighLevelNet, igf::Mask, nn::Mlp, nn::Adam, ad::Tape) through the calls stage 1 makes.
#pragma once

#include <cstdint>
#include <string>

#include "apes/algo/objectives/distillation.hpp"
#include "apes/autodiff.hpp"
#include "apes/core.hpp"
#include "apes/dist.hpp"
#include "apes/env.hpp"
#include "apes/igf.hpp"
#include "apes/methods/priors.hpp"
#include "apes/nn.hpp"
#include "apes/policy.hpp"

namespace apes::bench {

using Env = CorridorMaze<>;
constexpr int kLatents = 10;
using MaskedPrior = methods::Apes::prior;    // pi^H_0 on Attention(x_{t-20:t})
using PlainPrior = methods::ApesH20::prior;  // pi^H_0 on x_{t-20:t}
constexpr Index kIn = static_cast<Index>(igf::input_size_v<igf::History<20>, Env>);
// Issue 8 says 120 (20 x (5 observation values + 1 action)); stage 1's prior also gets each
// action's validity flag (env/history.hpp), so it sees 20 x 7 = 140 values, and so does this step.
static_assert(kIn == 140, "x_{t-20:t} on CorridorMaze: 20 blocks of s (5), a (1), valid (1)");
constexpr Index kHidden = 512;
constexpr Index kLargeRows = 3840;  // 128 episodes x 30 steps
constexpr Index kSmallRows = 128;
constexpr Index kEpisodeRows = 30;   // rows per episode in a batch
constexpr Index kEpisodeSteps = 24;  // valid rows per episode (the rest is padding)
constexpr double kBeta0 = 1.0;       // Stage1Config::beta_0 (paper)
constexpr double kAlphaM = 0.1;      // Stage1Config::alpha_m (paper, eq. 3)
constexpr double kLr = 3e-4;         // Stage1Config::lr
constexpr double kMaskLr = 3e-4;     // Stage1Config::mask_lr (paper preset)
constexpr std::uint64_t kSeed = 2023;

/// The flops of the step's matrix products, 2 m n k each: the forward pass (3 products), the
/// weight gradients (3) and the input gradients of layers 2 and 3; with the mask also layer 1's
/// input gradient (the mask is learnt, so dL/dx' is needed). Elementwise work is not counted.
inline double step_flops(Index rows, bool masked) {
  const double n = static_cast<double>(rows);
  const double l1 = 2.0 * n * double(kIn) * double(kHidden);
  const double l2 = 2.0 * n * double(kHidden) * double(kHidden);
  const double l3 = 2.0 * n * double(kHidden) * double(kLatents);
  return 3.0 * (l1 + l2 + l3) - (masked ? 0.0 : l1);
}
/// The flops of the batch-1 forward (three matrix-vector products).
inline double forward1_flops() {
  return 2.0 * double(kIn * kHidden + kHidden * kHidden + kHidden * kLatents);
}
constexpr Index kGemmM = 3840, kGemmN = 512, kGemmK = 512;
inline double gemm_flops() { return 2.0 * double(kGemmM) * double(kGemmN) * double(kGemmK); }

/// One batch: the inputs, pi's logits (the distillation target) and the valid-step mask.
struct Problem {
  MatrixR x;          // rows x 140
  MatrixR pi_logits;  // rows x 10
  MatrixR valid;      // rows x 1, 1 for a real step, 0 for padding
};

inline Problem make_problem(Index rows) {
  Rng rng(kSeed, 3);
  Problem p;
  p.x.resize(rows, kIn);
  for (Index i = 0; i < p.x.size(); ++i) p.x.data()[i] = static_cast<Real>(rng.normal());
  p.pi_logits.resize(rows, kLatents);
  for (Index i = 0; i < p.pi_logits.size(); ++i)
    p.pi_logits.data()[i] = static_cast<Real>(2.0 * rng.normal());
  p.valid.resize(rows, 1);
  for (Index i = 0; i < rows; ++i)
    p.valid(i, 0) = rows < kEpisodeRows || i % kEpisodeRows < kEpisodeSteps ? Real(1) : Real(0);
  return p;
}

/// The prior network of spec P, initialised as stage 1 initialises it (Glorot-uniform, zero
/// biases), with the mask's logits (if any) moved off the uniform initialisation, as after some
/// training (at l = 0 every weight is 1 and the mask's entropy gradient vanishes).
template <class P>
PriorNet<P, Env, kLatents> make_prior() {
  Rng init(kSeed, 2);
  ModuleConfig c;
  c.hidden = {kHidden, kHidden};
  PriorNet<P, Env, kLatents> net(c, c, init, P::kl_level == KlLevel::z ? "apes" : "prior");
  if constexpr (PriorNet<P, Env, kLatents>::attentive) {
    Rng r(kSeed, 4);
    auto& l = net.high().mask().parameter().value;
    for (Index j = 0; j < l.cols(); ++j) l(0, j) = static_cast<Real>(0.5 * r.normal());
  }
  return net;
}

/// The step of prior spec P on the apes tape, as Stage1::prior_loss and prior_step run it.
template <class P>
class ApesStep {
 public:
  using Net = PriorNet<P, Env, kLatents>;
  static constexpr bool masked = Net::attentive;

  ApesStep() : net_(make_prior<P>()), opt_(nn::AdamConfig{.lr = kLr}),
              mask_opt_(nn::AdamConfig{.lr = kMaskLr}) {}
  ApesStep(const ApesStep&) = delete;
  ApesStep& operator=(const ApesStep&) = delete;

  /// Zeroes the gradients, records the loss and runs backward; the gradients are left in the
  /// parameters. Returns the loss.
  Real loss_and_grad(const Problem& p) {
    nn::zero_grad(net_.parameters());
    nn::zero_grad(net_.mask_parameters());
    tape_.clear();
    auto& t = tape_;
    const ad::Var<Real> l0 = net_.high().forward(t, p.x);
    const ad::Var<Real> kl =
        algo::PriorDistillation::latent_kl<kLatents>(t, p.pi_logits, l0, p.valid);
    const algo::PriorDistillation distillation{kBeta0, kAlphaM};
    ad::Var<Real> loss;
    if constexpr (masked) {
      loss = distillation.loss(t, kl, net_.high().mask());
    } else {
      loss = distillation.loss(kl);
    }
    t.backward(loss);
    return loss.value()(0, 0);
  }
  void adam_step() {
    opt_.step(net_.parameters(), tape_.gemm_workspace());
    auto mask = net_.mask_parameters();
    if (!mask.empty()) mask_opt_.step(mask);
  }
  /// One training step: forward, backward, Adam. Returns the loss before the update.
  Real step(const Problem& p) {
    const Real loss = loss_and_grad(p);
    adam_step();
    return loss;
  }
  /// The tape-free forward of one row (the rollout path): pi^H_0's 10 logits.
  const MatrixR& forward1(const MatrixR& x1) const { return net_.high().forward(x1, ws_); }

  Net& net() { return net_; }
  ad::Tape<Real>& tape() { return tape_; }

 private:
  Net net_;
  nn::Adam<Real> opt_, mask_opt_;
  ad::Tape<Real> tape_;
  mutable typename Net::High::Workspace ws_;
};

using MaskedStep = ApesStep<MaskedPrior>;
using PlainStep = ApesStep<PlainPrior>;

}  // namespace apes::bench
