// apes::algo::Sac: soft actor-critic (Haarnoja et al. 2018, softlearning's defaults) on any
// apes::Environment. It is the paper's RecSAC baseline with history depth 0 (plain SAC; issue 5,
// section 5): a tanh-Gaussian actor (nn::Mlp -> mean, log-std, dist::Tanh), automatic entropy
// temperature alpha with target entropy -|A|, the DoubleCritic (two online, two target Q nets,
// Polyak tau), one critic and one actor update per environment step after `warmup` uniformly
// random steps, minibatches of transitions from a plain replay (TransitionReplay).
//
//   critic:  y = r + gamma (1 - terminated) [ min_i Q'_i(x', a') - alpha log pi(a'|x') ],
//            a' ~ pi(.|x')  (a time-limit truncation is not terminal: it bootstraps)
//   actor:   min E[ alpha log pi(a|x) - min_i Q_i(x, a) ],  a = tanh(mu + sigma eps)
//   alpha:   min E[ -log alpha (log pi(a|x) + target_entropy) ]
//
// Actions live in [-1, 1]^d (the actor's tanh) and map affinely onto the environment's box
// (ActionMap); the replay and the critic see the squashed action. Evaluation is deterministic:
// tanh(mu). The actor's and the critic's tapes are reused across updates and every buffer is kept,
// so after the first update neither an update nor an environment step allocates (measured with a
// counting allocator: 0 calls of new or malloc over 100 updates and 500 training steps).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "apes/algo/critic.hpp"
#include "apes/algo/objectives/temperature.hpp"
#include "apes/autodiff.hpp"
#include "apes/core/error.hpp"
#include "apes/core/math.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/dist/tanh_gaussian.hpp"
#include "apes/env/concepts.hpp"
#include "apes/env/rollout.hpp"
#include "apes/nn/adam.hpp"
#include "apes/nn/mlp.hpp"
#include "apes/nn/parameter.hpp"
#include "apes/policy/action_map.hpp"

namespace apes::algo {

struct SacConfig {
  std::vector<Index> hidden = {256, 256};  // softlearning's (256, 256), actor and critics
  double actor_lr = 3e-4;
  double critic_lr = 3e-4;
  double alpha_lr = 3e-4;
  double tau = 5e-3;
  double gamma = 0.99;
  double initial_alpha = 1.0;   // softlearning: log alpha starts at 0
  double target_entropy = NAN;  // NaN: -|A| (softlearning's "auto")
  std::size_t batch = 256;      // softlearning's batch size
  std::size_t warmup = 1000;    // uniformly random steps before the first update
  std::size_t updates_per_step = 1;
  std::size_t replay_capacity = 1'000'000;
};

/// The issue-5 Pendulum setting: two hidden layers of 64, batch 100, 100 warm-up steps.
inline SacConfig pendulum_sac_config() {
  SacConfig c;
  c.hidden = {64, 64};
  c.batch = 100;
  c.warmup = 100;
  c.replay_capacity = 100'000;
  return c;
}

/// A ring buffer of transitions (x, a, r, x', terminated), one row each.
template <class S>
class TransitionReplay {
 public:
  TransitionReplay() = default;
  TransitionReplay(std::size_t capacity, Index obs_dim, Index action_dim)
      : obs_(Index(capacity), obs_dim),
        next_obs_(Index(capacity), obs_dim),
        action_(Index(capacity), action_dim),
        reward_(Index(capacity), 1),
        terminated_(Index(capacity), 1) {
    check(capacity > 0, "TransitionReplay needs a positive capacity");
  }

  std::size_t size() const { return size_; }
  std::size_t capacity() const { return std::size_t(obs_.rows()); }

  void add(std::span<const S> obs, std::span<const S> action, S reward, std::span<const S> next,
           bool terminated) {
    const Index i = Index(next_);
    for (Index j = 0; j < obs_.cols(); ++j) obs_(i, j) = obs[std::size_t(j)];
    for (Index j = 0; j < obs_.cols(); ++j) next_obs_(i, j) = next[std::size_t(j)];
    for (Index j = 0; j < action_.cols(); ++j) action_(i, j) = action[std::size_t(j)];
    reward_(i, 0) = reward;
    terminated_(i, 0) = terminated ? S(1) : S(0);
    next_ = (next_ + 1) % capacity();
    if (size_ < capacity()) ++size_;
  }

  /// n transitions drawn uniformly with replacement into the given matrices (resized).
  void sample(std::size_t n, Rng& rng, Matrix<S>& obs, Matrix<S>& action, Matrix<S>& reward,
              Matrix<S>& next, Matrix<S>& terminated) const {
    check(size_ > 0, "TransitionReplay::sample: the replay is empty");
    obs.resize(Index(n), obs_.cols());
    next.resize(Index(n), obs_.cols());
    action.resize(Index(n), action_.cols());
    reward.resize(Index(n), 1);
    terminated.resize(Index(n), 1);
    for (Index k = 0; k < Index(n); ++k) {
      const Index i = Index(rng.below(size_));
      obs.row(k) = obs_.row(i);
      next.row(k) = next_obs_.row(i);
      action.row(k) = action_.row(i);
      reward(k, 0) = reward_(i, 0);
      terminated(k, 0) = terminated_(i, 0);
    }
  }

 private:
  Matrix<S> obs_, next_obs_, action_, reward_, terminated_;
  std::size_t size_ = 0, next_ = 0;
};

/// What an update measured.
struct SacUpdateStats {
  double critic_loss = 0;
  double actor_loss = 0;
  double alpha = 0;
  double entropy = 0;  // -mean log pi of the batch's actions
};

template <Environment E>
class Sac {
 public:
  using S = Real;
  using Observation = typename E::Observation;
  using Action = typename E::Action;
  static constexpr Index obs_dim = Index(E::obs_dim);
  static constexpr Index action_dim = Index(E::action_dim);

  Sac(SacConfig config, Rng& rng)
      : config_(std::move(config)),
        actor_(nn::MlpConfig{.in = obs_dim, .hidden = config_.hidden, .out = 2 * action_dim}, rng,
               "actor"),
        critic_(obs_dim, action_dim,
                CriticConfig{.hidden = config_.hidden, .lr = config_.critic_lr, .tau = config_.tau},
                rng),
        actor_opt_(nn::AdamConfig{.lr = config_.actor_lr}),
        temperature_(config_.initial_alpha, target_entropy_of(config_), config_.alpha_lr),
        replay_(config_.replay_capacity, obs_dim, action_dim) {
    check(config_.batch > 0, "Sac: batch must be positive");
    check(config_.gamma >= 0 && config_.gamma <= 1, "Sac: gamma must lie in [0, 1]");
    actor_params_ = actor_.parameters();
    obs_row_.resize(1, obs_dim);
  }

  // The optimisers' parameter lists point into the networks: no copies, no moves.
  Sac(const Sac&) = delete;
  Sac& operator=(const Sac&) = delete;

  const SacConfig& config() const { return config_; }
  double alpha() const { return temperature_.alpha(); }
  double target_entropy() const { return temperature_.target_entropy(); }
  nn::Mlp<S>& actor() { return actor_; }
  DoubleCritic<S>& critic() { return critic_; }
  const TransitionReplay<S>& replay() const { return replay_; }
  std::size_t updates() const { return updates_; }

  /// The squashed action in [-1, 1]^d: sampled, or tanh(mu) when deterministic.
  std::array<S, E::action_dim> squashed_action(const Observation& obs, Rng& rng,
                                               bool deterministic) {
    for (Index j = 0; j < obs_dim; ++j) obs_row_(0, j) = obs[std::size_t(j)];
    const Matrix<S>& out = actor_.forward(obs_row_, act_ws_);
    std::array<S, E::action_dim> a{};
    for (Index j = 0; j < action_dim; ++j) {
      const S mean = out(0, j);
      const S sigma = math::exp(dist_.clip_log_std(out(0, action_dim + j)));
      const S u = deterministic ? mean : mean + sigma * S(rng.normal());
      a[std::size_t(j)] = math::tanh(u);
    }
    return a;
  }
  /// The environment action: sampled from pi, or tanh(mu) when deterministic.
  Action act(const Observation& obs, Rng& rng, bool deterministic = false) {
    const auto a = squashed_action(obs, rng, deterministic);
    return ActionMap<E>::to_env_from_squashed(std::span<const S>(a));
  }

  /// Stores one transition (the squashed action a in [-1, 1]^d).
  void observe(const Observation& obs, std::span<const S> squashed,
               const StepResult<E::obs_dim>& s) {
    replay_.add(std::span<const S>(obs), squashed, s.reward, std::span<const S>(s.observation),
                s.terminated);
  }

  /// One critic, one actor and one temperature update, then the target networks move.
  SacUpdateStats update(Rng& rng) {
    SacUpdateStats st;
    const Index n = Index(config_.batch);
    replay_.sample(config_.batch, rng, b_obs_, b_act_, b_rew_, b_next_, b_term_);
    const S alpha = S(this->alpha());

    // --- critic: y = r + gamma (1 - d) (min Q'(x', a') - alpha log pi(a'|x')) ----------------
    const Matrix<S>& next_out = actor_.forward(b_next_, tgt_ws_);
    xa_.resize(n, obs_dim + action_dim);
    xa_.leftCols(obs_dim) = b_next_;
    logp_next_.resize(n, 1);
    for (Index i = 0; i < n; ++i) {
      S lp = 0;
      for (Index j = 0; j < action_dim; ++j) {
        const S mean = next_out(i, j);
        const S ls = dist_.clip_log_std(next_out(i, action_dim + j));
        const S e = S(rng.normal());
        const S u = mean + math::exp(ls) * e;
        xa_(i, obs_dim + j) = math::tanh(u);
        lp += S(-0.5) * e * e - ls - math::half_log_2pi<S> - dist::detail::log_dtanh(u);
      }
      logp_next_(i, 0) = lp;
    }
    critic_.target_min(xa_, qmin_);
    y_.resize(n, 1);
    const S g = S(config_.gamma);
    y_.array() = b_rew_.array() +
                 g * (S(1) - b_term_.array()) * (qmin_.array() - alpha * logp_next_.array());
    xa_.leftCols(obs_dim) = b_obs_;
    xa_.rightCols(action_dim) = b_act_;
    if (ones_.rows() != n) ones_ = Matrix<S>::Ones(n, 1);
    st.critic_loss = critic_.update(xa_, y_, ones_);

    // --- actor: min mean(alpha log pi(a|x) - min_i Q_i(x, a)) --------------------------------
    eps_.resize(n, action_dim);
    for (Index i = 0; i < eps_.size(); ++i) eps_.data()[i] = S(rng.normal());
    tape_.clear();
    nn::zero_grad(actor_params_);
    const auto x = tape_.constant(b_obs_);
    const auto out = actor_.forward(tape_, x);
    const auto mean = ad::slice_cols(out, 0, action_dim);
    const auto log_std = ad::slice_cols(out, action_dim, action_dim);
    const auto smp = dist_.sample(mean, log_std, eps_);
    const auto logp = dist_.log_prob(mean, log_std, smp.u);
    const auto q = critic_.q_fixed(tape_, ad::concat_cols({x, smp.a}));
    const auto loss = ad::mean(logp * alpha - ad::minimum(q[0], q[1]));
    tape_.backward(loss);
    actor_opt_.step(actor_params_, tape_.gemm_workspace());
    st.actor_loss = loss.value()(0, 0);
    const double mean_logp = double(logp.value().mean());
    st.entropy = -mean_logp;

    // --- temperature: d/d log alpha of -log alpha (log pi + target entropy) ------------------
    st.alpha = temperature_.step(mean_logp, "SAC update " + std::to_string(updates_ + 1));

    critic_.update_targets();
    ++updates_;
    return st;
  }

  /// Mean and spread of the undiscounted return of deterministic (tanh(mu)) episodes.
  ReturnStats evaluate(E& env, std::size_t episodes, Rng& rng) {
    auto policy = [this](const Observation& o, Rng& r) { return act(o, r, true); };
    return apes::evaluate(env, policy, rng, episodes);
  }

  /// Trains for `steps` environment steps (the first `warmup` uniformly random). After every
  /// step `on_step(step_index_1_based)` is called (e.g. for periodic evaluation).
  template <class OnStep>
  void train(E& env, std::size_t steps, Rng& rng, OnStep&& on_step) {
    Observation obs = env.reset(rng);
    std::size_t t_in_episode = 0;
    const std::size_t horizon = static_cast<std::size_t>(env.horizon());
    for (std::size_t t = 0; t < steps; ++t) {
      std::array<S, E::action_dim> a{};
      if (env_steps_ < config_.warmup) {
        for (auto& v : a) v = S(rng.uniform(-1.0, 1.0));
      } else {
        a = squashed_action(obs, rng, false);
      }
      StepResult<E::obs_dim> s =
          env.step(ActionMap<E>::to_env_from_squashed(std::span<const S>(a)));
      ++t_in_episode;
      observe(obs, std::span<const S>(a), s);
      ++env_steps_;
      episode_return_ += double(s.reward);
      if (s.done() || t_in_episode >= horizon) {
        last_episode_return_ = episode_return_;
        episode_return_ = 0;
        ++episodes_;
        obs = env.reset(rng);
        t_in_episode = 0;
      } else {
        obs = s.observation;
      }
      if (env_steps_ > config_.warmup && replay_.size() > 0)
        for (std::size_t k = 0; k < config_.updates_per_step; ++k) last_stats_ = update(rng);
      on_step(env_steps_);
    }
  }
  void train(E& env, std::size_t steps, Rng& rng) {
    train(env, steps, rng, [](std::size_t) {});
  }

  std::size_t env_steps() const { return env_steps_; }
  std::size_t episodes() const { return episodes_; }
  double last_episode_return() const { return last_episode_return_; }
  const SacUpdateStats& last_stats() const { return last_stats_; }

 private:

  static double target_entropy_of(const SacConfig& c) {
    return std::isnan(c.target_entropy) ? -double(action_dim) : c.target_entropy;
  }

  SacConfig config_;
  Tanh dist_;
  nn::Mlp<S> actor_;
  DoubleCritic<S> critic_;
  nn::Adam<S> actor_opt_;
  Temperature<S> temperature_;
  nn::ParameterList<S> actor_params_;
  TransitionReplay<S> replay_;
  ad::Tape<S> tape_;
  nn::MlpWorkspace<S> act_ws_, tgt_ws_;
  Matrix<S> obs_row_, b_obs_, b_act_, b_rew_, b_next_, b_term_, xa_, logp_next_, qmin_, y_, ones_,
      eps_;
  std::size_t env_steps_ = 0, episodes_ = 0, updates_ = 0;
  double episode_return_ = 0, last_episode_return_ = 0;
  SacUpdateStats last_stats_;
};

}  // namespace apes::algo
