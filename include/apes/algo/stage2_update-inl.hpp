// apes::Stage2's update: batch assembly, pi's forward pass, the latents' actions, Retrace targets,
// the critic step and the policy step.
// Part of apes::Stage2: included by algo/stage2.hpp after the class, never on its own.
#pragma once

namespace apes {

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
const Stage2Losses& Stage2<E, PolicySpec, FlatSpec, M>::update() {
  const std::size_t B = static_cast<std::size_t>(config_.batch_episodes);
  sample_.resize(B);
  replay_.sample(sample_, rng_);
  batch_.assemble(replay_, sample_);
  gather_episodes();
  const MatrixR& x = critic_input();
  const MatrixR& valid = batch_.valid();

  // pi at every row (x_0 .. x_L of each episode): logits (and heads) on the policy tape.
  tape_.clear();
  nn::zero_grad(trainable_);
  Forward f = policy_forward();
  sample_latent_actions(f);

  // --- critic ---------------------------------------------------------------------------
  exec_a_ = math::tanh(batch_.targets().array()).matrix();
  concat_into(xa_, x, exec_a_);
  auto tq = critic_->target_q(xa_);
  q1_ = *tq[0];
  q2_ = *tq[1];
  critic_->latent_q(true, x, std::span<const MatrixR>(az_), lq_);
  actor_.value(lq_[0], value1_);
  actor_.value(lq_[1], value2_);
  log_ratio(f);
  retrace_targets();
  losses_.critic = critic_->update(xa_, y_, valid);
  algo::check_finite("critic",
                     {{"loss", losses_.critic},
                      {"mean Retrace target", losses_.target_mean},
                      {"gradient norm", critic_->last_grad_norm()}},
                     step_name());

  // --- policy ---------------------------------------------------------------------------
  policy_step(f, x, valid);
  critic_->update_targets();
  ++updates_;
  return losses_;
}

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
void Stage2<E, PolicySpec, FlatSpec, M>::gather_episodes() {
  const std::size_t B = sample_.size();
  const Index T = static_cast<Index>(horizon_);
  length_.resize(B);
  terminated_.resize(Index(B));
  reward_.setZero(Index(B), T);
  log_mu_.setZero(Index(B), T);
  for (std::size_t b = 0; b < B; ++b) {
    const auto& ep = replay_[sample_[b]];
    length_[b] = static_cast<Index>(ep.length());
    terminated_(Index(b)) = ep.terminated || !config_.bootstrap_time_limit;
    for (std::size_t t = 0; t < ep.length(); ++t) {
      reward_(Index(b), Index(t)) = ep.rewards[t];
      log_mu_(Index(b), Index(t)) = ep.log_mu[t];
    }
  }
}

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
auto Stage2<E, PolicySpec, FlatSpec, M>::policy_forward() -> Forward {
  return actor_.forward(tape_, batch_);
}

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
void Stage2<E, PolicySpec, FlatSpec, M>::sample_latent_actions(const Forward& f) {
  const Index n = batch_.rows();
  const Tanh& dist = actor_.distribution();
  const std::size_t na = static_cast<std::size_t>(Actor::actions);
  eps_.resize(na);
  uz_.resize(na);
  az_.resize(na);
  for (std::size_t zi = 0; zi < na; ++zi) {
    const Index z = static_cast<Index>(zi);
    eps_[zi].resize(n, d);
    uz_[zi].resize(n, d);
    for (Index i = 0; i < n; ++i)
      for (Index j = 0; j < d; ++j) {
        const Real e = static_cast<Real>(rng_.normal());
        const auto [mu, ls] = actor_.head(f, i, z, j);
        eps_[zi](i, j) = e;
        uz_[zi](i, j) = mu + math::exp(dist.clip_log_std(ls)) * e;
      }
    az_[zi] = math::tanh(uz_[zi].array()).matrix();
  }
}

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
void Stage2<E, PolicySpec, FlatSpec, M>::log_ratio(const Forward& f) {
  const Index B = Index(sample_.size()), T = Index(horizon_), S = T + 1;
  const MatrixR& u = batch_.targets();
  ratio_.setZero(B, T);
  for (Index b = 0; b < B; ++b)
    for (Index t = 0; t < length_[std::size_t(b)]; ++t) {
      const Index row = b * S + t;
      const Real lp = actor_.log_prob_row(f, u, row);
      ratio_(b, t) = lp - log_mu_(b, t);
    }
}

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
void Stage2<E, PolicySpec, FlatSpec, M>::retrace_targets() {
  const Index B = Index(sample_.size()), T = Index(horizon_), S = T + 1;
  const Eigen::Map<const MatrixR> q1(q1_.data(), B, S), q2(q2_.data(), B, S);
  in1_.reward = reward_;
  in1_.q = q1.leftCols(T);
  in1_.value = Eigen::Map<const MatrixR>(value1_.data(), B, S);
  in1_.log_ratio = ratio_;
  in1_.length = length_;
  in1_.terminated = std::span<const bool>(terminated_.data(), std::size_t(terminated_.size()));
  in2_.reward = reward_;
  in2_.q = q2.leftCols(T);
  in2_.value = Eigen::Map<const MatrixR>(value2_.data(), B, S);
  in2_.log_ratio = ratio_;
  in2_.length = in1_.length;
  in2_.terminated = in1_.terminated;
  algo::double_retrace_targets(in1_, in2_, config_.gamma, config_.retrace_lambda, targets_,
                               scratch_, traces_);
  y_.setZero(B * S, 1);
  Eigen::Map<MatrixR>(y_.data(), B, S).leftCols(T) = targets_;
  double csum = 0, ysum = 0, steps = 0;
  for (Index b = 0; b < B; ++b)
    for (Index t = 0; t < length_[std::size_t(b)]; ++t) {
      csum += config_.retrace_lambda > 0 ? traces_(b, t) / config_.retrace_lambda : 0;
      ysum += targets_(b, t);
      ++steps;
    }
  losses_.ratio_mean = csum / steps;
  losses_.target_mean = ysum / steps;
}

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
void Stage2<E, PolicySpec, FlatSpec, M>::policy_step(const Forward& f, const MatrixR& x,
                                                     const MatrixR& valid) {
  auto& t = tape_;
  algo::PolicyStepInputs<E, Actor, Prior> in{t,   f,     actor_,     prior_, *critic_, batch_,
                                             x,   valid, eps_,       az_,    config_,  temperature_,
                                             lq_, qz_,   step_name()};
  const ad::Var<Real> loss = Objective::loss(in, losses_);
  t.backward(loss);
  const double norm = config_.grad_clip > 0 ? nn::clip_grad_norm(trainable_, config_.grad_clip)
                                            : nn::grad_norm(trainable_);
  algo::check_finite("pi",
                     {{"loss", double(loss.value()(0, 0))},
                      {"q_mean", losses_.q_mean},
                      {"kl_prior", losses_.kl_prior},
                      {"kl_uniform", losses_.kl_uniform},
                      {"gradient norm", norm}},
                     step_name());
  pi_opt_.step(trainable_, tape_.gemm_workspace());
}

}  // namespace apes
