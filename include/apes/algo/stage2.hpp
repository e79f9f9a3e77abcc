// apes::Stage2: the paper's stage 2 (section 4, appendix A.3, D.3): the modules a method reuses
// from stage 1 are frozen, a new high-level policy pi^H is created, and it is trained on the
// transfer task with KL-regularised off-policy RL over whole episodes, with a Retrace(lambda)
// double critic.
//
// Collection (appendix A, algorithm "collect" with dag = False): the agent acts with samples of
// its current policy; every step stores the executed action, the reward and the behaviour
// density log mu(a_t | x_t) (the exact mixture), and whole episodes go into an episode replay.
//
// Critic (appendix A.3, eq. "retrace", "TD"): Q(x_k, a) on the tiled history and task (the
// input of pi^H, history depth 24) and the squashed action; two online and two target networks
// (Polyak rate = the "Q update rate"); Retrace targets over entire sampled episodes with
// c_t = lambda min(1, pi(a_t|x_t) / mu(a_t|x_t)) and V(x) = E_pi Q'(x, .) (exact over z, one
// action per latent), computed with each target network, their minimum the target; a time-limit
// end bootstraps from V(x_L), a terminal end does not; padded steps are masked out. As in the
// paper's eq. "retrace", V holds no KL or entropy term: the regulariser acts on the policy only.
//
// Policy objectives (eq. 3, appendix A.2, eq. 9), expectations over the valid steps of a batch:
//   latent level, frozen shared pi^L (Apes, ApesH20, ApesH10, ApesH1, ApesS, ApesNoPrior):
//     max  sum_z pi^H(z|x) min_i Q_i(x, a_z)  -  beta_0 KL(pi^H || pi^H_0)  -  beta_u KL(pi^H || U)
//     a_z ~ pi^L(.|s, z) from the frozen low level, one draw per latent: exact over z, and the
//     KLs are exact categorical KLs. ApesNoPrior has no pi^H_0: its uniform weight is
//     beta_0 + beta_u (the uniform prior takes the learnt prior's place).
//   action level, new pi^H and pi^L (ApesH1KlA, ApesH1Flat, HierRecSac) or a flat pi (RecSac):
//     max  sum_z pi^H(z|x) [ min_i Q_i(x, a_z) - beta_0 (log pi(a_z) - log pi_0(a_z))
//                            - beta_u (log pi(a_z) - log U(a_z)) ]
//     a_z = tanh(mu_z + sigma_z eps) reparameterised, pi's and pi_0's mixture densities exact.
//     The two methods without a prior (HierRecSac, RecSac) are SAC: their regulariser is
//     alpha log pi(a) with softlearning's automatic temperature (target entropy -|A|).
//
// Composition: pi's shape is the actor M::actor names (algo/stage2_actors.hpp), the policy loss
// the objective M::objective names (algo/stage2_objectives.hpp), the frozen prior a Stage2Prior
// of M::prior; this class holds what every method shares (collection, replay, batch, critic,
// Retrace, the loop, evaluation, checkpoints and state) and does not branch on the method.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "apes/algo/critic.hpp"
#include "apes/algo/objectives/temperature.hpp"
#include "apes/algo/retrace.hpp"
#include "apes/algo/stage1_config.hpp"
#include "apes/algo/stage2_actors.hpp"
#include "apes/algo/stage2_config.hpp"
#include "apes/algo/stage2_objectives.hpp"
#include "apes/algo/stage2_types.hpp"
#include "apes/algo/training_state.hpp"
#include "apes/autodiff.hpp"
#include "apes/core/clock.hpp"
#include "apes/core/error.hpp"
#include "apes/core/math.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/data.hpp"
#include "apes/dist.hpp"
#include "apes/env/concepts.hpp"
#include "apes/env/rollout.hpp"
#include "apes/igf.hpp"
#include "apes/nn.hpp"
#include "apes/policy.hpp"

namespace apes {

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
class Stage2 {
 public:
  /// pi's shape and the policy objective, as the method names them (algo/stage2_actors.hpp,
  /// algo/stage2_objectives.hpp), and the frozen prior (or none).
  using Actor = typename M::actor::template type<E, PolicySpec, FlatSpec>;
  using Objective = typename M::objective;
  using Prior = algo::Stage2Prior<typename M::prior, E, PolicySpec::latents>;
  static constexpr bool flat = Actor::flat;
  static constexpr bool has_prior = Prior::present;
  /// Whether the method reuses stage-1 modules (its prior, or pi^L).
  static constexpr bool needs_stage1 = Actor::reuses_low_level || has_prior;
  static constexpr int K = PolicySpec::latents;
  static constexpr Index d = static_cast<Index>(E::action_dim);
  using HighIgf = typename PolicySpec::high::igf;
  using LowIgf = typename PolicySpec::low::igf;
  using CriticIgf = HighIgf;  // Q sees pi^H's input (the paper: same history depth)
  using Hier = HierarchicalPolicy<PolicySpec, E, Real>;
  using FlatPi = FlatNet<FlatSpec, E, Real>;
  using Observation = typename E::Observation;
  using Action = typename E::Action;
  using Callback = std::function<void(const Stage2Progress&)>;
  using Checkpoint = std::function<void()>;

  static_assert(!(Actor::reuses_low_level && Objective::level == KlLevel::a),
                "a reused (frozen) low level is regularised at the latent level");
  static_assert(std::same_as<typename FlatSpec::igf, HighIgf>,
                "RecSAC's flat policy sees pi^H's input (x_k)");

  /// `stage1` is needed when the method reuses stage-1 modules (a prior or pi^L); else ignored.
  /// `environment` is copied for every episode (then set to `task`): settings given to its
  /// constructor reach training. E need not be default-constructible when one is given.
  Stage2(const Stage2Config& config, const typename E::Task& task,
         const Stage1Modules* stage1 = nullptr, E environment = E());

  Stage2(const Stage2&) = delete;
  Stage2& operator=(const Stage2&) = delete;
  ~Stage2();

  const Stage2Config& config() const { return config_; }
  std::size_t horizon() const { return horizon_; }
  std::int64_t env_steps() const { return env_steps_; }
  std::int64_t updates() const { return updates_; }
  std::int64_t episodes() const { return episodes_; }
  const data::EpisodeReplay<E>& replay() const { return replay_; }
  algo::DoubleCritic<Real>& critic() { return *critic_; }
  double alpha() const { return temperature_.alpha(); }
  /// The trainable policy parameters (pi^H, plus pi^L or the flat pi when they are new).
  const nn::ParameterList<Real>& trainable() const { return trainable_; }
  Hier& policy() requires(!flat) { return actor_.net(); }
  FlatPi& flat_policy() requires flat { return actor_.net(); }
  /// The frozen prior pi_0 as stage 1 trained it (an empty stand-in for a method without one).
  auto& prior() { return prior_.net(); }

  // --- collection ---------------------------------------------------------------------------

  /// Runs one training episode with the current policy (sampled actions) into the replay;
  /// returns its return. Calls `after_step()` after every env step (used by train()).
  template <class AfterStep>
  double collect_episode(AfterStep&& after_step) {
    data::Episode<E>& ep = episode_;
    E env = begin_episode(ep, collect_rng_);
    double ret = 0;
    while (ep.actions.size() < horizon_) {
      Real log_mu = 0;
      const Action a = act(ep, false, collect_rng_, &log_mu);
      const auto s = env.step(a);
      ep.actions.push_back(a);
      ep.targets.push_back(a);
      ep.rewards.push_back(static_cast<Real>(s.reward));
      ep.log_mu.push_back(log_mu);
      ep.observations.push_back(s.observation);
      ret += static_cast<double>(s.reward);
      ++env_steps_;
      const bool done = s.done() || ep.actions.size() >= horizon_;
      if (done) {
        ep.terminated = s.terminated;
        ep.ret = ret;
        ep.success = success_of(env);
        replay_.add(ep);
        ++episodes_;
        push_return(ret);
      }
      after_step();
      if (done) break;
    }
    return ret;
  }

  // --- one update ---------------------------------------------------------------------------

  /// One critic step, one policy step (and a temperature step for SAC methods), then the target
  /// critics move by tau.
  const Stage2Losses& update();

  // --- training loop ------------------------------------------------------------------------

  /// Collects env_steps steps (updating as configured) with learning-curve evaluations every
  /// eval_every steps; `callback` sees progress every log_every steps and at the end.
  /// `checkpoint` is called at the end of the first episode after every checkpoint_every env
  /// steps and after the last episode (before the final curve point): there save_state()
  /// captures everything needed to continue. A trainer restored with load_state() continues
  /// where the saved one stood.
  ///
  /// A non-finite loss or gradient norm stops training with an apes::Error naming the module
  /// (critic, pi, temperature), the losses and the update and env step.
  void train(const Callback& callback = {}, const Checkpoint& checkpoint = {});

  // --- evaluation ---------------------------------------------------------------------------

  /// Returns of `episodes` evaluation episodes on the transfer task (sampled actions, or argmax z
  /// and the mean action with eval_deterministic).
  ReturnStats evaluate(std::int64_t episodes, Rng rng);

  /// The run's final evaluation: eval_episodes episodes (or `episodes`) from the run's own
  /// evaluation stream, so that a trainer restored from a run's checkpoint repeats its result.
  ReturnStats final_evaluation(std::optional<std::int64_t> episodes = std::nullopt) {
    return evaluate(episodes.value_or(config_.eval_episodes), Rng(config_.seed, 30));
  }

  /// The final evaluation (eval_episodes episodes) and the run's counters and curve.
  Stage2Result result();

  // --- checkpoints --------------------------------------------------------------------------

  /// Writes the trained modules into `dir`: pi_h.params (and pi_l.params or pi.params when the
  /// method trains them) and the four critics (critic.params).
  void save_checkpoint(const std::filesystem::path& dir);
  /// Reads what save_checkpoint() wrote into a trainer of the same configuration (and stage-1
  /// modules): the trained policy and critics, not the rest of the training state (load_state).
  void load_checkpoint(const std::filesystem::path& dir);

  /// The whole training state (algo/training_state.hpp): every network (the frozen reused modules
  /// too, so that a resumed run does not depend on the stage-1 files staying the same), every
  /// optimiser, the temperature, both random streams, the replay, the counters, the recent
  /// returns, the learning curve and the last losses. A trainer of the same configuration that
  /// load_state()s it continues bit-identically.
  template <algo::StateWriter W>
  void save_state(W& w);
  /// Restores what save_state() wrote (this trainer must have the saved run's configuration).
  template <algo::StateReader C>
  void load_state(const C& ck);

  // --- acting in your own loop --------------------------------------------------------------

  /// A fresh copy of the environment on the transfer task, reset with `rng`, and `ep` cleared to
  /// hold its first observation: step the copy with action(), appending each action and the
  /// observation after it to `ep` (apes render draws a trained policy this way).
  E begin_episode(data::Episode<E>& ep, Rng& rng) const {
    E env = environment_;
    env.set_task(task_);
    ep.clear();
    ep.observations.push_back(env.reset(rng));
    ep.task = task_features(env);
    ep.task_id = task_.id;
    return env;
  }

  /// The policy's action at the last step of `ep`: a sample, or with `deterministic` argmax z
  /// and the mean action (as evaluate() acts with eval_deterministic). It uses the trainer's
  /// workspaces: one thread at a time per trainer.
  Action action(const data::Episode<E>& ep, bool deterministic, Rng& rng) {
    return act(ep, deterministic, rng, nullptr);
  }

 private:
  using Forward = algo::ActorForward;

  static const Stage2Config& checked(const Stage2Config& c) {
    if (auto problem = c.validate()) throw Error(*problem, "Stage2Config");
    check(c.env_steps > 0 && c.batch_episodes > 0 && c.update_every > 0 &&
              c.updates_per_round > 0 && c.replay_capacity > 0 && c.eval_every > 0 &&
              c.curve_episodes > 0 && c.eval_episodes > 0 && c.log_every > 0,
          "Stage2Config: counts must be positive");
    check(c.retrace_lambda >= 0 && c.retrace_lambda <= 1,
          "Stage2Config: retrace_lambda must lie in [0, 1]");
    check(c.gamma >= 0 && c.gamma <= 1, "Stage2Config: gamma must lie in [0, 1]");
    check(c.initial_alpha > 0, "Stage2Config: initial_alpha must be positive");
    return c;
  }
  static std::size_t horizon_of(const E& prototype, const typename E::Task& task) {
    E env = prototype;
    env.set_task(task);
    return static_cast<std::size_t>(env.horizon());
  }
  static void concat_into(MatrixR& out, const MatrixR& left, const MatrixR& right) {
    out.resize(left.rows(), left.cols() + right.cols());
    out.leftCols(left.cols()) = left;
    out.rightCols(right.cols()) = right;
  }
  /// Both online and both target critics.
  nn::ParameterList<Real> critic_parameters() {
    nn::ParameterList<Real> q;
    for (std::size_t i = 0; i < 2; ++i) {
      for (auto* p : critic_->online(i).parameters()) q.push_back(p);
      for (auto* p : critic_->target(i).parameters()) q.push_back(p);
    }
    return q;
  }
  nlohmann::json losses_json() const {
    const Stage2Losses& l = losses_;
    return {{"critic", algo::exact(l.critic)},
            {"q_mean", algo::exact(l.q_mean)},
            {"kl_prior", algo::exact(l.kl_prior)},
            {"kl_uniform", algo::exact(l.kl_uniform)},
            {"alpha", algo::exact(l.alpha)},
            {"ratio_mean", algo::exact(l.ratio_mean)},
            {"target_mean", algo::exact(l.target_mean)}};
  }
  /// The update being computed, for fault messages.
  std::string step_name() const {
    return "update " + std::to_string(updates_ + 1) + " (env step " + std::to_string(env_steps_) +
           ")";
  }

  // --- acting -------------------------------------------------------------------------------

  /// The action at the last step of `ep` (batch 1, tape-free); log mu of the stored (clipped)
  /// action into *log_mu when given.
  Action act(const data::Episode<E>& ep, bool deterministic, Rng& rng, Real* log_mu) {
    return actor_.act(ep, deterministic, rng, log_mu, config_.action_clip);
  }

  // --- the update's pieces ------------------------------------------------------------------

  void gather_episodes();

  Forward policy_forward();

  /// One action per latent and row: u_z = mu_z + sigma_z eps_z, a_z = tanh(u_z) (n x d each).
  void sample_latent_actions(const Forward& f);

  /// log pi(a_t|x_t) - log mu(a_t|x_t) at the executed actions (B x T).
  void log_ratio(const Forward& f);

  void retrace_targets();

  void policy_step(const Forward& f, const MatrixR& x, const MatrixR& valid);

  /// The critic's input: the batch's CriticIgf rows, with the validity flags multiplied by 0
  /// under validity_flags "drop" (a copy; otherwise the batch's own matrix).
  const MatrixR& critic_input() {
    const MatrixR& x = batch_.template input<CriticIgf>();
    if (critic_flag_cols_.empty()) return x;
    critic_x_ = x;
    for (const Index j : critic_flag_cols_) critic_x_.col(j).setZero();
    return critic_x_;
  }

  void push_return(double r) {
    recent_[recent_next_ % recent_.size()] = r;
    ++recent_next_;
  }
  double recent_return() const {
    const std::size_t n = std::min(recent_next_, recent_.size());
    if (n == 0) return NAN;
    double s = 0;
    for (std::size_t i = 0; i < n; ++i) s += recent_[i];
    return s / double(n);
  }

  Stage2Config config_;
  E environment_;  // copied for every episode
  typename E::Task task_;
  std::size_t horizon_;
  Rng rng_, collect_rng_;
  data::EpisodeReplay<E> replay_;
  data::Batch<E> batch_;
  Actor actor_;
  Prior prior_;
  std::optional<algo::DoubleCritic<Real>> critic_;
  nn::ParameterList<Real> trainable_;
  nn::Adam<Real> pi_opt_;
  algo::Temperature<Real> temperature_;  // SAC methods only (RecSac, HierRecSac)
  data::Episode<E> episode_, eval_episode_;
  std::vector<std::size_t> sample_;
  ad::Tape<Real> tape_;
  MatrixR exec_a_, xa_, q1_, q2_, value1_, value2_, critic_x_;
  std::vector<Index> critic_flag_cols_;  // the critic input's validity flags, when dropped
  MatrixR reward_, log_mu_, ratio_, targets_, scratch_, traces_, y_, qz_;
  std::vector<MatrixR> eps_, uz_, az_;
  std::array<MatrixR, 2> lq_;
  std::vector<Index> length_;
  Eigen::Matrix<bool, Eigen::Dynamic, 1> terminated_;  // contiguous bools for the span
  algo::RetraceInputs<Real> in1_, in2_;
  Stage2Losses losses_;
  std::array<double, 20> recent_{};
  std::size_t recent_next_ = 0;
  std::int64_t env_steps_ = 0, updates_ = 0, episodes_ = 0;
  double train_seconds_ = 0;
  std::vector<std::pair<std::int64_t, double>> curve_;
};

}  // namespace apes

// The heavy members are defined out of the class, in the two files below, so that they are not
// inline: an explicit instantiation declaration (apes/paper/corridor.hpp, with
// APES_PRECOMPILED_TRAINERS) then keeps their code out of every translation unit that uses a
// trainer the apes_precompiled library has compiled once. The destructor is declared for the same
// reason (an implicit one is inline). save_state() and load_state() are member templates, which
// the class's instantiation leaves out: the build instantiates them once for io's checkpoint
// types (precompiled/state.hpp).
#include "apes/algo/stage2_run-inl.hpp"
#include "apes/algo/stage2_update-inl.hpp"
