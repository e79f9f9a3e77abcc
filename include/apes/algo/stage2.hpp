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
#include "apes/algo/objectives/action_kl.hpp"
#include "apes/algo/objectives/latent_kl.hpp"
#include "apes/algo/objectives/temperature.hpp"
#include "apes/algo/retrace.hpp"
#include "apes/algo/stage1_config.hpp"
#include "apes/algo/stage2_config.hpp"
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

/// A stage-2 method: its run-time name, its prior (a PriorSpec, or any other type for "none") and
/// its stage-2 shape (methods/priors.hpp).
template <class M>
concept Stage2Method = requires {
  { M::name } -> std::convertible_to<std::string_view>;
  typename M::prior;
  { M::reuses_low_level } -> std::convertible_to<bool>;
  { M::flat_policy } -> std::convertible_to<bool>;
  { M::kl_level } -> std::convertible_to<KlLevel>;
};

/// Where the reused modules come from: a stage-1 checkpoint directory (Stage1::save_checkpoint)
/// and the module sizes of that run (its config.json).
struct Stage1Modules {
  std::filesystem::path checkpoint;
  std::vector<std::int64_t> high_hidden = {512, 512};
  std::vector<std::int64_t> low_hidden = {512, 512};
  std::vector<std::int64_t> prior_hidden = {512, 512};
  double low_log_std_min = -20, low_log_std_max = -3;
  double prior_log_std_min = -20, prior_log_std_max = 2;
  igf::MaskForm mask_form = igf::MaskForm::Rescaled;  // the attentive prior's mask
  bool scale_prior_inputs = false;                     // prior_input_scale "layout"

  /// The modules of a stage-1 run with configuration `c` whose checkpoint is in `dir`.
  static Stage1Modules of(const Stage1Config& c, std::filesystem::path dir) {
    Stage1Modules m;
    m.checkpoint = std::move(dir);
    m.high_hidden = c.high_hidden;
    m.low_hidden = c.low_hidden;
    m.prior_hidden = c.prior_hidden;
    m.low_log_std_min = c.low_log_std_min;
    m.low_log_std_max = c.low_log_std_max;
    m.prior_log_std_min = c.prior_log_std_min;
    m.prior_log_std_max = c.prior_log_std_max;
    m.mask_form = igf::mask_form(c.mask_form);
    m.scale_prior_inputs = c.prior_input_scale == "layout";
    return m;
  }
};

/// The losses and statistics of one update.
struct Stage2Losses {
  double critic = 0;       // sum_i masked_mean((Q_i - Y)^2) / 2
  double q_mean = 0;       // mean online min Q at the policy's actions
  double kl_prior = 0;     // E KL(pi || pi_0) at the method's level (0 without a prior)
  double kl_uniform = 0;   // E KL(pi || U) at the method's level (sampled at level a)
  double alpha = 0;        // SAC temperature (RecSac, HierRecSac), else 0
  double ratio_mean = 0;   // mean truncated importance weight c_t / lambda
  double target_mean = 0;  // mean Retrace target
};

struct Stage2Progress {
  std::int64_t env_steps = 0;
  std::int64_t total_env_steps = 0;
  std::int64_t updates = 0;
  std::int64_t episodes = 0;
  double seconds = 0;
  double train_return = 0;   // mean return of the last (up to) 20 training episodes
  double eval_return = NAN;  // the latest learning-curve point (NaN before the first)
  const Stage2Losses* losses = nullptr;
};

struct Stage2Result {
  double return_mean = 0, return_std = 0, success_rate = 0;
  std::int64_t eval_episodes = 0;
  std::int64_t env_steps = 0, updates = 0, episodes = 0;
  double train_seconds = 0;
  std::vector<std::pair<std::int64_t, double>> curve;  // [env_steps, return_mean]
};

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
class Stage2 {
 public:
  static constexpr bool flat = M::flat_policy;
  static constexpr bool reuse_low = M::reuses_low_level;
  static constexpr bool has_prior = PriorSpec<typename M::prior>;
  static constexpr KlLevel level = M::kl_level;
  static constexpr bool sac = !has_prior && level == KlLevel::a;  // RecSac, HierRecSac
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

  static_assert(!(reuse_low && flat), "a flat policy has no low level to reuse");
  static_assert(!(reuse_low && level == KlLevel::a),
                "a reused (frozen) low level is regularised at the latent level");
  static_assert(!has_prior || PolicySpec::latents == K);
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
  Hier& policy() requires(!flat) { return pi_; }
  FlatPi& flat_policy() requires flat { return pi_flat_; }
  /// The frozen prior pi_0 as stage 1 trained it (an empty stand-in for a method without one).
  auto& prior() { return prior_; }

  // --- collection ---------------------------------------------------------------------------

  /// Runs one training episode with the current policy (sampled actions) into the replay;
  /// returns its return. Calls `after_step()` after every env step (used by train()).
  template <class AfterStep>
  double collect_episode(AfterStep&& after_step) {
    E env = environment_;
    env.set_task(task_);
    data::Episode<E>& ep = episode_;
    ep.clear();
    ep.observations.push_back(env.reset(collect_rng_));
    ep.task = task_features(env);
    ep.task_id = task_.id;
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

  /// The final evaluation (eval_episodes episodes) and the run's counters and curve.
  Stage2Result result();

  // --- checkpoints --------------------------------------------------------------------------

  /// Writes the trained modules into `dir`: pi_h.params (and pi_l.params or pi.params when the
  /// method trains them) and the four critics (critic.params).
  void save_checkpoint(const std::filesystem::path& dir);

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

 private:
  /// pi's values at every batch row; Var members are on tape_.
  struct Forward {
    ad::Var<Real> logits;                // n x K (hierarchical)
    GaussianHeads<ad::Var<Real>> heads;  // n x K d each (new low level) or n x d (flat)
  };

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
  static std::vector<Index> to_index(const std::vector<std::int64_t>& v) {
    return std::vector<Index>(v.begin(), v.end());
  }
  static ModuleConfig module(const std::vector<std::int64_t>& hidden, double ls_min = -20,
                             double ls_max = 2) {
    ModuleConfig m;
    m.hidden = to_index(hidden);
    m.tanh = Tanh{ls_min, ls_max};
    return m;
  }
  static void concat_into(MatrixR& out, const MatrixR& left, const MatrixR& right) {
    out.resize(left.rows(), left.cols() + right.cols());
    out.leftCols(left.cols()) = left;
    out.rightCols(right.cols()) = right;
  }
  static constexpr int num_actions() { return flat ? 1 : K; }

  /// Every policy parameter, trained or frozen.
  nn::ParameterList<Real> policy_parameters() {
    if constexpr (flat) {
      return pi_flat_.all_parameters();
    } else {
      return pi_.all_parameters();
    }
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

  // The prior-specific members are templates (P is always M::prior) so that the explicit
  // instantiation of a method without such a prior does not instantiate them.
  template <class P = typename M::prior>
  void register_prior_inputs() {
    if constexpr (requires { typename P::flat; }) {
      batch_.template add_input<typename P::flat::igf>();
    } else {
      batch_.template add_input<typename P::high::igf>();
      if constexpr (requires { typename P::low; })
        batch_.template add_input<typename P::low::igf>();
    }
  }

  // --- acting -------------------------------------------------------------------------------

  /// The action at the last step of `ep` (batch 1, tape-free); log mu of the stored (clipped)
  /// action into *log_mu when given.
  Action act(const data::Episode<E>& ep, bool deterministic, Rng& rng, Real* log_mu);

  // --- the update's pieces ------------------------------------------------------------------

  void gather_episodes();

  Forward policy_forward();

  const Tanh& distribution() const {
    if constexpr (flat) {
      return pi_flat_.distribution();
    } else {
      return pi_.distribution();
    }
  }

  /// The pre-squash mean and log-std of action component (z, j) at row i.
  std::pair<Real, Real> head(const Forward& f, Index i, Index z, Index j) const {
    if constexpr (!flat && reuse_low) {
      const Index w = K * d;
      return {low_heads_(i, z * d + j), low_heads_(i, w + z * d + j)};
    } else {
      return {f.heads.mean.value()(i, z * d + j), f.heads.log_std.value()(i, z * d + j)};
    }
  }

  /// One action per latent and row: u_z = mu_z + sigma_z eps_z, a_z = tanh(u_z) (n x d each).
  void sample_latent_actions(const Forward& f);

  /// log pi(a_t|x_t) - log mu(a_t|x_t) at the executed actions (B x T).
  void log_ratio(const Forward& f);

  void retrace_targets();

  /// The prior's tape-free latent logits (latent-level prior).
  template <class P = typename M::prior>
  const MatrixR& prior_logits() {
    return prior_.high().forward(batch_.template input<typename P::high::igf>(), prior_ws_);
  }

  void policy_step(const Forward& f, const MatrixR& x, const MatrixR& valid);

  /// The action-level prior's outputs on the tape (its parameters are frozen: never stepped).
  template <class P = typename M::prior>
  void prior_forward(ad::Var<Real>& l0, ad::Var<Real>& mean, ad::Var<Real>& log_std) {
    nn::zero_grad(prior_.all_parameters());
    if constexpr (requires { typename P::flat; }) {
      const auto h = prior_.net().forward(tape_, batch_.template input<typename P::flat::igf>());
      mean = h.mean;
      log_std = h.log_std;
    } else {
      auto& mix = prior_.mixture();
      l0 = mix.high().forward(tape_, batch_.template input<typename P::high::igf>());
      const auto h = mix.low().forward(tape_, batch_.template input<typename P::low::igf>());
      mean = h.mean;
      log_std = h.log_std;
    }
  }
  template <class P = typename M::prior>
  ad::Var<Real> prior_log_prob(ad::Var<Real> l0, ad::Var<Real> mean, ad::Var<Real> log_std,
                               ad::Var<Real> u) {
    if constexpr (requires { typename P::flat; }) {
      (void)l0;
      return prior_.net().distribution().log_prob(mean, log_std, u);
    } else {
      return mixture_log_prob<Real>(prior_.mixture().distribution(), l0, mean, log_std, u);
    }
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

  struct NoNet {
    nn::ParameterList<Real> all_parameters() { return {}; }
  };
  // PriorNet needs a valid PriorSpec (named only then); NoNet stands in otherwise.
  template <bool P, class = void>
  struct prior_type {
    using type = NoNet;
  };
  template <class V>
  struct prior_type<true, V> {
    using type = PriorNet<typename M::prior, E, K, Real>;
  };
  using PriorType = typename prior_type<has_prior>::type;

  Stage2Config config_;
  E environment_;  // copied for every episode
  typename E::Task task_;
  std::size_t horizon_;
  Rng rng_, collect_rng_;
  data::EpisodeReplay<E> replay_;
  data::Batch<E> batch_;
  Hier pi_;
  FlatPi pi_flat_;
  PriorType prior_;
  std::optional<algo::DoubleCritic<Real>> critic_;
  nn::ParameterList<Real> trainable_;
  nn::Adam<Real> pi_opt_;
  algo::Temperature<Real> temperature_;  // SAC methods only (RecSac, HierRecSac)
  data::Episode<E> episode_, eval_episode_;
  std::vector<std::size_t> sample_;
  ad::Tape<Real> tape_;
  typename Hier::Workspace act_ws_;
  typename FlatPi::Workspace flat_ws_;
  typename Hier::Low::Workspace low_ws_;
  template <class N>
  static auto prior_workspace() {
    if constexpr (requires { typename N::High::Workspace; }) {
      return typename N::High::Workspace{};
    } else {
      return 0;
    }
  }
  decltype(prior_workspace<PriorType>()) prior_ws_;
  MatrixR xh1_, xl1_, weights_, low_heads_, exec_a_, xa_, q1_, q2_, value1_, value2_;
  MatrixR reward_, log_mu_, ratio_, targets_, scratch_, traces_, y_, qz_, packed_, logit_row_;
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

// The heavy members are defined out of the class, so that they are not inline: an explicit
// instantiation declaration (apes/methods/trainers.hpp, with APES_PRECOMPILED_TRAINERS) then
// keeps their code out of every translation unit that uses a trainer the apes_trainers library
// has compiled once. The destructor is declared for the same reason (an implicit one is inline).
// save_state() and load_state() are member templates, which the class's instantiation leaves
// out: the build instantiates them once for io's checkpoint types (apps/trainers/state.hpp).

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
Stage2<E, PolicySpec, FlatSpec, M>::~Stage2() = default;

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
template <algo::StateWriter W>
void Stage2<E, PolicySpec, FlatSpec, M>::save_state(W& w) {
  nlohmann::json state = {
      {"env_steps", env_steps_},        {"updates", updates_},
      {"episodes", episodes_},          {"train_seconds", train_seconds_},
      {"rng", algo::rng_to_json(rng_)}, {"collect_rng", algo::rng_to_json(collect_rng_)},
      {"recent_next", recent_next_},    {"losses", losses_json()}};
  nlohmann::json recent = nlohmann::json::array(), curve = nlohmann::json::array();
  for (double r : recent_) recent.push_back(algo::exact(r));
  for (const auto& [steps, ret] : curve_) curve.push_back({steps, algo::exact(ret)});
  state["recent"] = recent;
  state["curve"] = curve;
  const nlohmann::json none = nlohmann::json::object();
  w.add_parameters("pi", policy_parameters(), none);
  if constexpr (has_prior) w.add_parameters("prior", prior_.all_parameters(), none);
  w.add_parameters("critic", critic_parameters(), none);
  w.add_parameters("log_alpha", temperature_.parameters(), none);
  algo::save_adam(w, "adam-pi", pi_opt_, trainable_, state);
  algo::save_adam(w, "adam-alpha", temperature_.optimizer(), temperature_.parameters(), state);
  algo::save_adam(w, "adam-critic", critic_->optimizer(), critic_->parameters(), state);
  const auto replay = algo::replay_to_bytes(replay_);
  w.add_bytes("replay", replay);
  w.add_json("state", state);
}

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
template <algo::StateReader C>
void Stage2<E, PolicySpec, FlatSpec, M>::load_state(const C& ck) {
  const nlohmann::json state = ck.read_json("state");
  auto pi = policy_parameters(), q = critic_parameters();
  ck.load_parameters("pi", pi);
  if constexpr (has_prior) {
    auto prior = prior_.all_parameters();
    ck.load_parameters("prior", prior);
  }
  ck.load_parameters("critic", q);
  ck.load_parameters("log_alpha", temperature_.parameters());
  algo::load_adam(ck, "adam-pi", pi_opt_, trainable_, state);
  algo::load_adam(ck, "adam-alpha", temperature_.optimizer(), temperature_.parameters(), state);
  algo::load_adam(ck, "adam-critic", critic_->optimizer(), critic_->parameters(), state);
  algo::replay_from_bytes(ck.read_bytes("replay"), replay_, "the saved replay");
  try {
    env_steps_ = state.at("env_steps").get<std::int64_t>();
    updates_ = state.at("updates").get<std::int64_t>();
    episodes_ = state.at("episodes").get<std::int64_t>();
    train_seconds_ = state.at("train_seconds").get<double>();
    rng_ = algo::rng_from_json(state.at("rng"), "stage 2 state");
    collect_rng_ = algo::rng_from_json(state.at("collect_rng"), "stage 2 state");
    const auto& recent = state.at("recent");
    check(recent.size() == recent_.size(), "the saved recent returns have another length");
    for (std::size_t i = 0; i < recent_.size(); ++i) recent_[i] = algo::exact_double(recent[i]);
    recent_next_ = state.at("recent_next").get<std::size_t>();
    curve_.clear();
    for (const auto& point : state.at("curve"))
      curve_.emplace_back(point.at(0).get<std::int64_t>(), algo::exact_double(point.at(1)));
    const auto& l = state.at("losses");
    losses_.critic = algo::exact_double(l.at("critic"));
    losses_.q_mean = algo::exact_double(l.at("q_mean"));
    losses_.kl_prior = algo::exact_double(l.at("kl_prior"));
    losses_.kl_uniform = algo::exact_double(l.at("kl_uniform"));
    losses_.alpha = algo::exact_double(l.at("alpha"));
    losses_.ratio_mean = algo::exact_double(l.at("ratio_mean"));
    losses_.target_mean = algo::exact_double(l.at("target_mean"));
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("the saved training state is malformed: ") + e.what(),
                "stage 2 state");
  }
}

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
Stage2<E, PolicySpec, FlatSpec, M>::Stage2(const Stage2Config& config, const typename E::Task& task,
                                           const Stage1Modules* stage1, E environment)
    : config_(checked(config)),
      environment_(std::move(environment)),
      task_(task),
      horizon_(horizon_of(environment_, task)),
      rng_(config.seed, 10),
      collect_rng_(config.seed, 11),
      replay_(static_cast<std::size_t>(config.replay_capacity)),
      batch_(horizon_, config.action_clip, true),
      pi_opt_(nn::AdamConfig{.lr = config.pi_lr}),
      temperature_(config.initial_alpha, config.target_entropy_per_dim * double(d),
                   config.alpha_lr) {
  if constexpr (has_prior || reuse_low)
    check(stage1 != nullptr, std::string("method ") + std::string(M::name) +
                                 " reuses stage-1 modules: give the stage-1 run (--from)");
  if (config.pretrained_high_level) {
    check(!flat, std::string("method ") + std::string(M::name) +
                     " has no high level to take from stage 1 (pretrained_high_level)");
    check(stage1 != nullptr,
          "pretrained_high_level reuses stage 1's pi^H: give the stage-1 run (--from)");
  }
  Rng init(config.seed, 12);
  // Table 5's covariate-shift variant starts pi^H from stage 1's (and trains it); pi^H then
  // has stage 1's sizes.
  ModuleConfig high =
      module(config.pretrained_high_level ? stage1->high_hidden : config.high_hidden);
  if constexpr (flat) {
    pi_flat_ = FlatPi(module(config.low_hidden, config.low_log_std_min, config.low_log_std_max),
                      init, "pi");
  } else {
    ModuleConfig low =
        reuse_low ? module(stage1->low_hidden, stage1->low_log_std_min, stage1->low_log_std_max)
                  : module(config.low_hidden, config.low_log_std_min, config.low_log_std_max);
    pi_ = Hier(high, low, init, "pi");
    if (config.pretrained_high_level)
      nn::load_parameters(stage1->checkpoint / "pi_h.params", pi_.high().all_parameters());
    if constexpr (reuse_low)
      nn::load_parameters(stage1->checkpoint / "pi_l.params", pi_.low().all_parameters());
  }
  if constexpr (has_prior) {
    ModuleConfig prior_high = module(stage1->prior_hidden);
    ModuleConfig prior_low =
        module(stage1->prior_hidden, stage1->prior_log_std_min, stage1->prior_log_std_max);
    prior_high.mask_form = prior_low.mask_form = stage1->mask_form;
    prior_high.scale_inputs = prior_low.scale_inputs = stage1->scale_prior_inputs;
    prior_ = PriorType(prior_high, prior_low, init, std::string(M::name));
    nn::load_parameters(stage1->checkpoint / (std::string(M::name) + ".params"),
                        prior_.all_parameters());
  }
  critic_.emplace(static_cast<Index>(igf::input_size_v<CriticIgf, E>), d,
                  algo::CriticConfig{to_index(config.critic_hidden), config.q_lr, config.tau,
                                     config.q_grad_clip},
                  init);
  if constexpr (flat) {
    trainable_ = pi_flat_.all_parameters();
  } else if constexpr (reuse_low) {
    trainable_ = pi_.high().all_parameters();
  } else {
    trainable_ = pi_.all_parameters();
  }
  batch_.template add_input<HighIgf>();
  batch_.template add_input<LowIgf>();
  if constexpr (has_prior) register_prior_inputs();
  episode_.reserve(horizon_);
}

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
const Stage2Losses& Stage2<E, PolicySpec, FlatSpec, M>::update() {
  const std::size_t B = static_cast<std::size_t>(config_.batch_episodes);
  sample_.resize(B);
  replay_.sample(sample_, rng_);
  batch_.assemble(replay_, sample_);
  gather_episodes();
  const MatrixR& x = batch_.template input<CriticIgf>();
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
  if constexpr (flat) {
    value1_ = lq_[0];
    value2_ = lq_[1];
  } else {
    value1_ = (weights_.array() * lq_[0].array()).rowwise().sum().matrix();
    value2_ = (weights_.array() * lq_[1].array()).rowwise().sum().matrix();
  }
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
void Stage2<E, PolicySpec, FlatSpec, M>::train(const Callback& callback,
                                               const Checkpoint& checkpoint) {
  const auto start = std::chrono::steady_clock::now();
  const double seconds_before = train_seconds_;
  bool running = true;
  auto report = [&] {
    if (!callback) return;
    Stage2Progress p;
    p.env_steps = env_steps_;
    p.total_env_steps = config_.env_steps;
    p.updates = updates_;
    p.episodes = episodes_;
    p.seconds = running ? seconds_before + seconds_since(start) : train_seconds_;
    p.train_return = recent_return();
    p.eval_return = curve_.empty() ? NAN : curve_.back().second;
    p.losses = &losses_;
    callback(p);
  };
  auto after_step = [&] {
    if (env_steps_ > config_.warmup_steps && !replay_.empty() &&
        (env_steps_ - config_.warmup_steps) % config_.update_every == 0)
      for (std::int64_t u = 0; u < config_.updates_per_round; ++u) update();
    if (env_steps_ % config_.eval_every == 0)
      curve_.emplace_back(
          env_steps_,
          evaluate(config_.curve_episodes, Rng(config_.seed, 20 + curve_.size())).mean());
    if (env_steps_ % config_.log_every == 0) report();
  };
  const std::int64_t every = config_.checkpoint_every;
  while (env_steps_ < config_.env_steps) {
    const std::int64_t first = env_steps_;
    collect_episode(after_step);
    if (checkpoint && every > 0 &&
        (env_steps_ / every != first / every || env_steps_ >= config_.env_steps)) {
      train_seconds_ = seconds_before + seconds_since(start);
      checkpoint();
    }
  }
  if (curve_.empty() || curve_.back().first != env_steps_)
    curve_.emplace_back(
        env_steps_, evaluate(config_.curve_episodes, Rng(config_.seed, 20 + curve_.size())).mean());
  train_seconds_ = seconds_before + seconds_since(start);
  running = false;
  report();
}

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E> ReturnStats
Stage2<E, PolicySpec, FlatSpec, M>::evaluate(std::int64_t episodes, Rng rng) {
  ReturnStats stats;
  for (std::int64_t e = 0; e < episodes; ++e) {
    E env = environment_;
    env.set_task(task_);
    data::Episode<E>& ep = eval_episode_;
    ep.clear();
    ep.observations.push_back(env.reset(rng));
    ep.task = task_features(env);
    RolloutResult r;
    while (r.length < horizon_) {
      const Action a = act(ep, config_.eval_deterministic, rng, nullptr);
      const auto s = env.step(a);
      ep.actions.push_back(a);
      ep.observations.push_back(s.observation);
      r.ret += static_cast<double>(s.reward);
      ++r.length;
      if (s.done()) break;
    }
    r.success = success_of(env);
    stats.add(r);
  }
  return stats;
}

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E> Stage2Result
Stage2<E, PolicySpec, FlatSpec, M>::result() {
  const ReturnStats s = evaluate(config_.eval_episodes, Rng(config_.seed, 30));
  Stage2Result r;
  r.return_mean = s.mean();
  r.return_std = s.stddev();
  r.success_rate = s.success_rate();
  r.eval_episodes = config_.eval_episodes;
  r.env_steps = env_steps_;
  r.updates = updates_;
  r.episodes = episodes_;
  r.train_seconds = train_seconds_;
  r.curve = curve_;
  return r;
}

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
void Stage2<E, PolicySpec, FlatSpec, M>::save_checkpoint(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  const nlohmann::json meta = {{"stage", 2}, {"method", std::string(M::name)}};
  if constexpr (flat) {
    nn::save_parameters(dir / "pi.params", pi_flat_.all_parameters(), meta);
  } else {
    nn::save_parameters(dir / "pi_h.params", pi_.high().all_parameters(), meta);
    if constexpr (!reuse_low)
      nn::save_parameters(dir / "pi_l.params", pi_.low().all_parameters(), meta);
  }
  nn::save_parameters(dir / "critic.params", critic_parameters(), meta);
}

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
auto Stage2<E, PolicySpec, FlatSpec, M>::act(const data::Episode<E>& ep, bool deterministic,
                                             Rng& rng, Real* log_mu) -> Action {
  const std::size_t t = ep.actions.size();
  constexpr auto hs = igf::input_size_v<HighIgf, E>;
  xh1_.resize(1, static_cast<Index>(hs));
  igf::Input<HighIgf, E>::write(t, ep.observations, ep.actions, ep.task,
                                std::span<Real>(xh1_.data(), hs));
  std::array<Real, E::action_dim> u{};
  const Tanh& dist = distribution();
  const MatrixR* logits = nullptr;
  const MatrixR* heads = nullptr;
  if constexpr (flat) {
    // A flat head is a packed low level with one component.
    heads = &pi_flat_.forward(xh1_, flat_ws_);
    sample_component(dist, *heads, 0, 0, deterministic, rng, std::span<Real>(u));
  } else {
    constexpr auto ls = igf::input_size_v<LowIgf, E>;
    xl1_.resize(1, static_cast<Index>(ls));
    igf::Input<LowIgf, E>::write(t, ep.observations, ep.actions, ep.task,
                                 std::span<Real>(xl1_.data(), ls));
    logits = &pi_.high().forward(xh1_, act_ws_.high);
    heads = &pi_.low().forward(xl1_, act_ws_.low);
    const Index z =
        deterministic ? Categorical<K>::mode(*logits, 0) : Categorical<K>::sample(*logits, 0, rng);
    sample_component(dist, *heads, 0, z, deterministic, rng, std::span<Real>(u));
  }
  const Action a = ActionMap<E>::to_env(std::span<const Real>(u));
  if (log_mu) {
    // The density of the action as stored (clipped before atanh), so that the ratio pi / mu
    // of an update compares the same value.
    std::array<Real, E::action_dim> uc{};
    ActionMap<E>::target(a, config_.action_clip, std::span<Real>(uc));
    if constexpr (flat) {
      Real lp = 0;
      for (Index j = 0; j < d; ++j) {
        const Real lsd = dist.clip_log_std((*heads)(0, d + j));
        const Real e = (uc[std::size_t(j)] - (*heads)(0, j)) * math::exp(-lsd);
        lp += Real(-0.5) * e * e - lsd - math::half_log_2pi<Real> -
              dist::detail::log_dtanh(uc[std::size_t(j)]);
      }
      *log_mu = lp;
    } else {
      *log_mu =
          mixture_log_prob_packed_row<Real>(dist, *logits, *heads, 0, std::span<const Real>(uc));
    }
  }
  return a;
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
  Forward f;
  if constexpr (flat) {
    f.heads = pi_flat_.forward(tape_, batch_.template input<HighIgf>());
  } else {
    f.logits = pi_.high().forward(tape_, batch_.template input<HighIgf>());
    weights_ = ad::eval::softmax_rows(f.logits.value());
    if constexpr (reuse_low) {
      low_heads_ = pi_.low().forward(batch_.template input<LowIgf>(), low_ws_);  // frozen
    } else {
      f.heads = pi_.low().forward(tape_, batch_.template input<LowIgf>());
    }
  }
  return f;
}

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
void Stage2<E, PolicySpec, FlatSpec, M>::sample_latent_actions(const Forward& f) {
  const Index n = batch_.rows();
  const Tanh& dist = distribution();
  const std::size_t na = static_cast<std::size_t>(num_actions());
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
        const auto [mu, ls] = head(f, i, z, j);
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
  const Tanh& dist = distribution();
  ratio_.setZero(B, T);
  for (Index b = 0; b < B; ++b)
    for (Index t = 0; t < length_[std::size_t(b)]; ++t) {
      const Index row = b * S + t;
      Real lp = 0;
      if constexpr (flat) {
        lp = dist.log_prob_row(f.heads.mean.value(), f.heads.log_std.value(), u, row);
      } else if constexpr (reuse_low) {
        lp = mixture_log_prob_packed_row<Real>(
            dist, f.logits.value(), low_heads_, row,
            std::span<const Real>(u.row(row).data(), std::size_t(d)));
      } else {
        packed_.resize(1, 2 * K * d);
        packed_.leftCols(K * d) = f.heads.mean.value().row(row);
        packed_.rightCols(K * d) = f.heads.log_std.value().row(row);
        logit_row_ = f.logits.value().row(row);
        lp = mixture_log_prob_packed_row<Real>(
            dist, logit_row_, packed_, 0, std::span<const Real>(u.row(row).data(), std::size_t(d)));
      }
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
  ad::Var<Real> loss;
  if constexpr (level == KlLevel::z) {
    // Q at each latent's (frozen) action: values only, the gradient flows through pi^H(z|x).
    critic_->latent_q(false, x, std::span<const MatrixR>(az_), lq_);
    qz_ = lq_[0].cwiseMin(lq_[1]);
    const MatrixR* prior = nullptr;
    if constexpr (has_prior) prior = &prior_logits();
    const auto v = algo::LatentKl<K>{config_.beta_0, config_.beta_u}(t, f.logits, qz_, prior, valid);
    loss = v.loss;
    losses_.q_mean = v.q_mean;
    losses_.kl_uniform = v.kl_uniform;
    if constexpr (has_prior) losses_.kl_prior = v.kl_prior;
  } else {
    // Action level: reparameterised a_z, exact mixture densities.
    const Real alpha = Real(this->alpha());
    const Tanh& dist = distribution();
    const algo::ActionKl objective{config_.beta_0, config_.beta_u, d};
    std::vector<ad::Var<Real>> terms, logps, qs, logp0s;
    [[maybe_unused]] ad::Var<Real> l0, h0m, h0s;
    if constexpr (has_prior) prior_forward(l0, h0m, h0s);
    const auto xin = t.constant(x);
    for (int zi = 0; zi < num_actions(); ++zi) {
      const std::size_t z = static_cast<std::size_t>(zi);
      ad::Var<Real> u;
      if constexpr (flat) {
        u = f.heads.mean +
            ad::exp(dist.clip_log_std(f.heads.log_std)) * policy_detail::view(t, eps_[z]);
      } else {
        u = ad::slice_cols(f.heads.mean, Index(z) * d, d) +
            ad::exp(dist.clip_log_std(ad::slice_cols(f.heads.log_std, Index(z) * d, d))) *
                policy_detail::view(t, eps_[z]);
      }
      const auto a = ad::tanh(u);
      const auto qv = critic_->q_fixed(t, ad::concat_cols({xin, a}));
      const auto qmin = ad::minimum(qv[0], qv[1]);
      ad::Var<Real> logp;
      if constexpr (flat) {
        logp = dist.log_prob(f.heads.mean, f.heads.log_std, u);
      } else {
        logp = mixture_log_prob(dist, f.logits, f.heads, u);
      }
      ad::Var<Real> term;
      if constexpr (sac) {
        term = algo::Temperature<Real>::term(qmin, logp, alpha);
      } else if constexpr (has_prior) {
        const auto logp0 = prior_log_prob(l0, h0m, h0s, u);
        term = objective.term(qmin, logp, &logp0);
        logp0s.push_back(logp0);
      } else {
        term = objective.term(qmin, logp, nullptr);
      }
      terms.push_back(term);
      logps.push_back(logp);
      qs.push_back(qmin);
    }
    ad::Var<Real> total, mean_logp, mean_q, mean_logp0;
    if constexpr (flat) {
      total = ad::masked_mean(terms[0], valid);
      mean_logp = ad::masked_mean(logps[0], valid);
      mean_q = ad::masked_mean(qs[0], valid);
    } else {
      const auto q = ad::softmax_rows(f.logits);
      total = ad::masked_mean(ad::row_sum(q * ad::concat_cols(terms)), valid);
      const auto qd = policy_detail::view(t, weights_);
      mean_logp = ad::masked_mean(ad::row_sum(qd * ad::concat_cols(logps)), valid);
      mean_q = ad::masked_mean(ad::row_sum(qd * ad::concat_cols(qs)), valid);
      if constexpr (has_prior)
        mean_logp0 = ad::masked_mean(ad::row_sum(qd * ad::concat_cols(logp0s)), valid);
    }
    loss = -total;
    const double lp = mean_logp.value()(0, 0);
    losses_.q_mean = mean_q.value()(0, 0);
    losses_.kl_uniform = objective.kl_uniform(lp);
    if constexpr (has_prior) losses_.kl_prior = lp - mean_logp0.value()(0, 0);
    if constexpr (sac) losses_.alpha = temperature_.step(lp, step_name());
  }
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
