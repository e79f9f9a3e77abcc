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
  w.add_parameters("pi", actor_.all_parameters(), none);
  prior_.save(w);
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
  auto pi = actor_.all_parameters(), q = critic_parameters();
  ck.load_parameters("pi", pi);
  prior_.load(ck);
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
  check(!needs_stage1 || stage1 != nullptr,
        std::string("method ") + std::string(M::name) +
            " reuses stage-1 modules: give the stage-1 run (--from)");
  Rng init(config.seed, 12);
  actor_ = Actor(config, stage1, init, M::name);
  prior_ = Prior(stage1, init, M::name);
  critic_.emplace(static_cast<Index>(igf::input_size_v<CriticIgf, E>), d,
                  algo::CriticConfig{algo::actor_detail::to_index(config.critic_hidden),
                                     config.q_lr, config.tau, config.q_grad_clip},
                  init);
  if (config.validity_flags == "drop") critic_flag_cols_ = igf::validity_columns<CriticIgf, E>();
  trainable_ = actor_.trainable();
  batch_.template add_input<HighIgf>();
  batch_.template add_input<LowIgf>();
  prior_.register_inputs(batch_);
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
  const ReturnStats s = final_evaluation();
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
  actor_.save_checkpoint(dir, meta);
  nn::save_parameters(dir / "critic.params", critic_parameters(), meta);
}

template <class E, class PolicySpec, class FlatSpec, Stage2Method M>
requires TaskEnvironment<E> && std::copy_constructible<E>
void Stage2<E, PolicySpec, FlatSpec, M>::load_checkpoint(const std::filesystem::path& dir) {
  actor_.load_checkpoint(dir);
  nn::load_parameters(dir / "critic.params", critic_parameters());
}

}  // namespace apes
