// apes::Stage2's life cycle: construction, the training loop, evaluation, acting, checkpoints and
// the training state.
// Part of apes::Stage2: included by algo/stage2.hpp after the class, never on its own.
#pragma once

namespace apes {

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
    throw Error(std::string("the saved training state is malformed: ") + e.what(), "stage 2 state");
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
    data::Episode<E>& ep = eval_episode_;
    E env = begin_episode(ep, rng);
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

}  // namespace apes
