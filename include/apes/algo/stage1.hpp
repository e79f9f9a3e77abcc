// apes::Stage1: the paper's stage 1 (section 4.1, appendix A): one hierarchical policy pi learns
// from a scripted expert by variational behavioural cloning with DAgger while every prior of the
// ablation distils pi at the same time, gradients stopped from prior to policy, so that all
// priors learn from the same policy and the same data.
//
// Collection (appendix A, algorithm "collect"): episodes of uniformly drawn source tasks; at each
// step the agent acts with a sample of pi with probability dagger_rate and with the expert
// otherwise; the expert's action is always stored as the target, and the history holds the
// actions actually executed. Whole episodes go into an episode replay (data/).
//
// Policy loss per update (eq. 4 with r = 0; appendix A.2, eq. 6, importance weights ignored as
// the paper does):
//   beta_e * E[-log pi(a_expert | x)]                  exact mixture over z (the practical form of
//                                                      KL(pi || pi_e): the expert has no density)
//   + beta^z_u * E[KL(pi^H(.|x) || uniform)]           exact
//   + beta^a_u * E_{pi^H}[KL(pi^L(.|s, z) || uniform)] reparameterised sample per latent
// Prior losses (one per method, all against the same detached pi):
//   KL level z (prior shares pi^L):  beta_0 * E[KL(pi^H || pi^H_0)]      exact categorical
//   KL level a (own low level/flat): beta_0 * E[KL(pi || pi_0)]          sampled: one draw of
//       u ~ pi^L(.|z) for every latent z, weighted by pi^H(z|x) (an exact expectation over z),
//       with both mixtures' densities exact
//   + alpha_m * H(m) for an attentive prior (eq. 3).
// Expectations are over the valid (unpadded) steps of a batch of whole episodes.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <span>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include "apes/algo/objectives/distillation.hpp"
#include "apes/algo/stage1_config.hpp"
#include "apes/algo/stage1_types.hpp"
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
#include "apes/env/history.hpp"
#include "apes/env/rollout.hpp"
#include "apes/igf.hpp"
#include "apes/nn.hpp"
#include "apes/policy.hpp"

namespace apes {

template <class E, class PolicySpec, Stage1Method... Methods>
requires TaskEnvironment<E> && ExpertEnvironment<E> && std::copy_constructible<E>
class Stage1 {
 public:
  using Policy = HierarchicalPolicy<PolicySpec, E, Real>;
  using HighIgf = typename PolicySpec::high::igf;
  using LowIgf = typename PolicySpec::low::igf;
  static constexpr int K = PolicySpec::latents;
  static constexpr Index d = static_cast<Index>(E::action_dim);
  static constexpr std::size_t num_priors = sizeof...(Methods);
  using Observation = typename E::Observation;
  using Action = typename E::Action;
  using Callback = std::function<void(const Stage1Progress&)>;
  using Checkpoint = std::function<void()>;

  /// `environment` is copied for every episode (then set to the episode's task): settings given
  /// to its constructor reach training. E need not be default-constructible when one is given.
  explicit Stage1(const Stage1Config& config, E environment = E());
  Stage1(const Stage1&) = delete;
  Stage1& operator=(const Stage1&) = delete;
  ~Stage1();

  const Stage1Config& config() const { return config_; }
  Policy& policy() { return policy_; }
  const Policy& policy() const { return policy_; }
  const data::EpisodeReplay<E>& replay() const { return replay_; }
  std::int64_t updates() const { return updates_; }

  /// The prior network of method I (in the Methods... order).
  template <std::size_t I>
  auto& prior() {
    return std::get<I>(priors_).net;
  }
  static std::array<std::string_view, num_priors> prior_names() { return {Methods::name...}; }
  static std::array<KlLevel, num_priors> prior_levels() { return {Methods::prior::kl_level...}; }

  // --- collection ---------------------------------------------------------------------------

  /// Collects `n` DAgger episodes of uniformly drawn source tasks into the replay.
  void collect(std::int64_t n);

  // --- one update ---------------------------------------------------------------------------

  /// One gradient step of pi and of every prior on a batch of whole episodes.
  const Stage1Losses& update();

  /// Collects and updates as the configuration says; `callback` sees progress every log_every
  /// updates and after the last one. `checkpoint` is called at the end of the first collection
  /// and update iteration after every checkpoint_every updates and after the last one: there
  /// save_state() captures everything needed to continue. A trainer restored with load_state()
  /// continues where the saved one stood (the warm-up is not collected again).
  ///
  /// A non-finite loss or gradient norm stops training with an apes::Error naming the module, the
  /// losses and the update (the parameters of that module are not stepped).
  void train(const Callback& callback = {}, const Checkpoint& checkpoint = {});

  // --- evaluation ---------------------------------------------------------------------------

  /// Final KLs (over kl_eval_episodes replay episodes drawn with a fixed evaluation stream), mask
  /// entropies, and the returns of the deterministic policy, the expert and random actions on every
  /// source task.
  Stage1Result evaluate();

  /// The learnt mask of method `name` with its base IGF's layout (empty if it has none).
  std::vector<MaskValue> attention(std::string_view name) const {
    std::vector<MaskValue> out;
    std::apply([&](const auto&... slot) { (mask_values(slot, name, out), ...); }, priors_);
    return out;
  }

  // --- checkpoints --------------------------------------------------------------------------

  /// Writes pi^H, pi^L and every prior (nn's checked format) into `dir`: pi_h.params,
  /// pi_l.params and <method name>.params.
  void save_checkpoint(const std::filesystem::path& dir) const {
    std::filesystem::create_directories(dir);
    auto& self = const_cast<Stage1&>(*this);  // parameter lists are built from mutable modules
    nn::save_parameters(dir / "pi_h.params", self.policy_.high().all_parameters(),
                        meta("pi_h", "igf", igf::name<HighIgf>()));
    nn::save_parameters(dir / "pi_l.params", self.policy_.low().all_parameters(),
                        meta("pi_l", "igf", igf::name<LowIgf>()));
    std::apply([&](auto&... slot) { (save_slot(slot, dir), ...); }, self.priors_);
  }
  /// Loads a checkpoint written by save_checkpoint (same configuration) into this run.
  void load_checkpoint(const std::filesystem::path& dir) {
    nn::load_parameters(dir / "pi_h.params", policy_.high().all_parameters());
    nn::load_parameters(dir / "pi_l.params", policy_.low().all_parameters());
    std::apply([&](auto&... slot) { (load_slot(slot, dir), ...); }, priors_);
  }

  /// The whole training state (algo/training_state.hpp): pi, every prior, every optimiser, both
  /// random streams, the replay, the counters and the training time so far. A trainer of the
  /// same configuration that load_state()s it continues bit-identically.
  template <algo::StateWriter W>
  void save_state(W& w);
  /// Restores what save_state() wrote (this trainer must have the saved run's configuration).
  template <algo::StateReader C>
  void load_state(const C& ck);

 private:
  template <class M>
  struct Slot {
    using Method = M;
    using Net = PriorNet<typename M::prior, E, K, Real>;
    Net net;
    nn::Adam<Real> opt;
    nn::Adam<Real> mask_opt;
  };

  enum class Mode { dagger, deterministic, expert, random };

  static const Stage1Config& checked(const Stage1Config& c) {
    if (auto problem = c.validate()) throw Error(*problem, "Stage1Config");
    check(c.batch_episodes > 0 && c.episodes > 0 && c.episodes_per_iteration > 0 &&
              c.updates_per_iteration > 0 && c.replay_capacity > 0 && c.log_every > 0 &&
              c.kl_eval_episodes > 0 && c.eval_episodes_per_task > 0,
          "Stage1Config: counts must be positive");
    return c;
  }
  static std::size_t max_horizon(const E& prototype) {
    std::size_t h = 0;
    for (const auto& task : E::source_tasks()) {
      E env = prototype;
      env.set_task(task);
      h = std::max<std::size_t>(h, static_cast<std::size_t>(env.horizon()));
    }
    return h;
  }
  ModuleConfig module(const std::vector<std::int64_t>& hidden, bool policy_low = false,
                      bool prior_low = false) const {
    ModuleConfig m;
    m.hidden.assign(hidden.begin(), hidden.end());
    m.mask_form = igf::mask_form(config_.mask_form);
    if (policy_low) m.tanh = Tanh{config_.low_log_std_min, config_.low_log_std_max};
    if (prior_low) m.tanh = Tanh{config_.prior_log_std_min, config_.prior_log_std_max};
    return m;
  }
  static nlohmann::json meta(std::string_view module, std::string_view key,
                             std::string_view value) {
    return {{"module", std::string(module)}, {std::string(key), std::string(value)}, {"stage", 1}};
  }

  template <class Sl>
  void init_slot(Sl& slot, Rng& init) {
    ModuleConfig high = module(config_.prior_hidden);
    ModuleConfig low = module(config_.prior_hidden, false, true);
    high.scale_inputs = low.scale_inputs = config_.prior_input_scale == "layout";
    high.drop_validity_flags = low.drop_validity_flags = config_.prior_validity_flags == "drop";
    slot.net = typename Sl::Net(high, low, init, std::string(Sl::Method::name));
    slot.opt = nn::Adam<Real>(nn::AdamConfig{.lr = config_.lr});
    slot.mask_opt = nn::Adam<Real>(nn::AdamConfig{.lr = config_.mask_lr});
  }
  template <class Sl>
  void register_inputs(Sl&) {
    using P = typename Sl::Method::prior;
    if constexpr (requires { typename P::flat; }) {
      batch_.template add_input<typename P::flat::igf>();
    } else {
      if constexpr (igf::HasInput<typename P::high::igf>)
        batch_.template add_input<typename P::high::igf>();
      if constexpr (requires { typename P::low; })
        batch_.template add_input<typename P::low::igf>();
    }
  }

  // --- episodes -----------------------------------------------------------------------------

  /// Runs one episode of `task`; records it into `record` when given. Returns its outcome, and
  /// in `failure_cause` (when given, for environments that say it) why it failed.
  RolloutResult run_episode(const typename E::Task& task, Mode mode, Rng& rng,
                            data::Episode<E>* record, std::string* failure_cause = nullptr);

  /// pi's action at the last step of `ep` (batch 1, tape-free).
  Action policy_action(const data::Episode<E>& ep, bool deterministic, Rng& rng);

  // --- the policy's loss --------------------------------------------------------------------

  void fill_normal(MatrixR& m, Index rows, Index cols, Rng& rng) {
    m.resize(rows, cols);
    for (Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<Real>(rng.normal());
  }

  void policy_pass(bool train, Rng& rng);

  // --- the priors' losses -------------------------------------------------------------------

  static constexpr bool any_action_level = ((Methods::prior::kl_level == KlLevel::a) || ...);

  /// Draws one u ~ pi^L(.|z) per latent and row and pi's exact log-density there.
  void sample_policy_actions(Rng& rng);

  void prior_pass(bool train, Rng& rng);

  template <class Sl>
  void prior_loss(Sl& slot, bool train, std::size_t index, ad::Var<Real>& total) {
    using P = typename Sl::Method::prior;
    auto& t = prior_tape_;
    const MatrixR& valid = batch_.valid();
    if (train) {
      nn::zero_grad(slot.net.parameters());
      nn::zero_grad(slot.net.mask_parameters());
    }
    ad::Var<Real> kl;
    if constexpr (P::kl_level == KlLevel::z) {
      const MatrixR& x = input_of<typename P::high::igf>();
      const auto l0 = slot.net.high().forward(t, x);
      kl = algo::PriorDistillation::latent_kl<K>(t, pi_logits_, l0, valid);
    } else {
      std::vector<ad::Var<Real>> cols;
      if constexpr (requires { typename P::flat; }) {
        const auto h = slot.net.net().forward(t, batch_.template input<typename P::flat::igf>());
        for (const MatrixR& u : uz_)
          cols.push_back(
              slot.net.net().distribution().log_prob(h.mean, h.log_std, policy_detail::view(t, u)));
      } else {
        auto& mix = slot.net.mixture();
        const auto l0 = mix.high().forward(t, input_of<typename P::high::igf>());
        const auto h0 = mix.low().forward(t, batch_.template input<typename P::low::igf>());
        for (const MatrixR& u : uz_)
          cols.push_back(mixture_log_prob(mix.distribution(), l0, h0, policy_detail::view(t, u)));
      }
      kl = algo::PriorDistillation::action_kl(t, pi_weights_, pi_logp_weighted_, cols, valid);
    }
    losses_.prior_kl[index] = kl.value()(0, 0);
    losses_.mask_entropy_log10[index] = slot.net.mask_entropy_log10();
    const algo::PriorDistillation distillation{config_.beta_0, config_.alpha_m};
    ad::Var<Real> loss;
    if constexpr (Sl::Net::attentive) {
      loss = distillation.loss(t, kl, mask_of(slot.net));
    } else {
      loss = distillation.loss(kl);
    }
    total = total.valid() ? total + loss : loss;
  }

  /// The input matrix of IGF G (an input-free IGF gets an n x 0 matrix).
  template <class G>
  const MatrixR& input_of() {
    if constexpr (igf::HasInput<G>) {
      return batch_.template input<G>();
    } else {
      empty_.resize(batch_.rows(), 0);
      return empty_;
    }
  }

  template <class Net>
  static auto& mask_of(Net& net) {
    if constexpr (requires { net.net(); }) {
      return net.net().mask();
    } else {
      return net.high().mask();
    }
  }

  template <class Sl>
  void prior_step(Sl& slot, std::size_t index) {
    auto params = slot.net.parameters();
    auto mask = slot.net.mask_parameters();
    algo::check_finite("prior " + std::string(Sl::Method::name),
                       {{"KL", losses_.prior_kl[index]},
                        {"gradient norm", clipped_grad_norm(params)},
                        {"mask gradient norm", nn::grad_norm(mask)}},
                       step_name());
    slot.opt.step(params, prior_tape_.gemm_workspace());
    if (!mask.empty() && updates_ >= config_.mask_delay) slot.mask_opt.step(mask);
  }

  /// The global gradient norm of `params`, clipped to grad_clip afterwards when that is set.
  double clipped_grad_norm(nn::ParameterList<Real>& params) const {
    return config_.grad_clip > 0 ? nn::clip_grad_norm(params, config_.grad_clip)
                                 : nn::grad_norm(params);
  }
  /// The update being computed, for fault messages.
  std::string step_name() const {
    return "update " + std::to_string(updates_ + 1) + " (after " + std::to_string(episodes_) +
           " episodes)";
  }

  template <class W, class Sl>
  void save_slot_state(W& w, Sl& slot, nlohmann::json& state) {
    const std::string name(Sl::Method::name);
    w.add_parameters("prior-" + name, slot.net.all_parameters(), nlohmann::json::object());
    algo::save_adam(w, "adam-" + name, slot.opt, slot.net.parameters(), state);
    algo::save_adam(w, "adam-" + name + "-mask", slot.mask_opt, slot.net.mask_parameters(), state);
  }
  template <class C, class Sl>
  void load_slot_state(const C& ck, Sl& slot, const nlohmann::json& state) {
    const std::string name(Sl::Method::name);
    auto params = slot.net.all_parameters();
    ck.load_parameters("prior-" + name, params);
    algo::load_adam(ck, "adam-" + name, slot.opt, slot.net.parameters(), state);
    algo::load_adam(ck, "adam-" + name + "-mask", slot.mask_opt, slot.net.mask_parameters(), state);
  }

  template <class Sl>
  void mask_values(const Sl& slot, std::string_view name, std::vector<MaskValue>& out) const {
    if constexpr (Sl::Net::attentive) {
      if (Sl::Method::name != name) return;
      auto& net = const_cast<typename Sl::Net&>(slot.net);
      const auto& mask = mask_of(net);
      const auto layout = igf::Input<typename Sl::Method::prior::igf, E>::layout();
      const MatrixR w = mask.weights(), p = mask.probabilities();
      for (std::size_t j = 0; j < layout.size(); ++j)
        out.push_back({layout[j], static_cast<double>(w(0, static_cast<Index>(j))),
                       static_cast<double>(p(0, static_cast<Index>(j)))});
    }
  }

  template <class Sl>
  void save_slot(Sl& slot, const std::filesystem::path& dir) const {
    nn::save_parameters(dir / (std::string(Sl::Method::name) + ".params"),
                        slot.net.all_parameters(),
                        meta(Sl::Method::name, "kl_level", to_string(Sl::Method::prior::kl_level)));
  }
  template <class Sl>
  void load_slot(Sl& slot, const std::filesystem::path& dir) {
    nn::load_parameters(dir / (std::string(Sl::Method::name) + ".params"),
                        slot.net.all_parameters());
  }

  Stage1Config config_;
  E environment_;  // copied for every episode
  Rng rng_;
  Rng collect_rng_;
  Policy policy_;
  nn::Adam<Real> policy_opt_;
  std::tuple<Slot<Methods>...> priors_;
  data::EpisodeReplay<E> replay_;
  std::size_t horizon_;  // the longest source task's horizon (batch rows, episode reserve)
  data::Batch<E> batch_;
  data::Episode<E> episode_, scratch_;
  std::vector<std::size_t> sample_;
  ad::Tape<Real> tape_, prior_tape_;
  typename Policy::Workspace act_ws_;
  MatrixR xh1_, xl1_, eps_, eps_const_, empty_;
  MatrixR pi_logits_, pi_mean_, pi_log_std_, pi_weights_, pi_logp_weighted_;
  std::vector<MatrixR> uz_;
  Stage1Losses losses_;
  std::int64_t updates_ = 0;
  std::int64_t episodes_ = 0;
  double train_seconds_ = 0;
};

}  // namespace apes

// The heavy members are defined out of the class, in the file below, so that they are not
// inline: an explicit instantiation declaration (apes/paper/corridor.hpp, with
// APES_PRECOMPILED_TRAINERS) then keeps their code out of every translation unit that uses a
// trainer the apes_precompiled library has compiled once. The destructor is declared for the same
// reason (an implicit one is inline). save_state() and load_state() are member templates, which
// the class's instantiation leaves out: the build instantiates them once for io's checkpoint
// types (precompiled/state.hpp).
#include "apes/algo/stage1-inl.hpp"
