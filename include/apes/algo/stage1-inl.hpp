// apes::Stage1's members: construction, collection, the updates of pi and the priors, evaluation,
// checkpoints and the training state.
// Part of apes::Stage1: included by algo/stage1.hpp after the class, never on its own.
#pragma once

namespace apes {

template <class E, class PolicySpec, Stage1Method... Methods>
requires TaskEnvironment<E> && ExpertEnvironment<E> && std::copy_constructible<E>
    Stage1<E, PolicySpec, Methods...>::~Stage1() = default;

template <class E, class PolicySpec, Stage1Method... Methods>
requires TaskEnvironment<E> && ExpertEnvironment<E> && std::copy_constructible<E>
template <algo::StateWriter W>
void Stage1<E, PolicySpec, Methods...>::save_state(W& w) {
  nlohmann::json state = {{"updates", updates_},
                          {"episodes", episodes_},
                          {"train_seconds", train_seconds_},
                          {"rng", algo::rng_to_json(rng_)},
                          {"collect_rng", algo::rng_to_json(collect_rng_)}};
  w.add_parameters("pi_h", policy_.high().all_parameters(), nlohmann::json::object());
  w.add_parameters("pi_l", policy_.low().all_parameters(), nlohmann::json::object());
  algo::save_adam(w, "adam-pi", policy_opt_, policy_.parameters(), state);
  std::apply([&](auto&... slot) { (save_slot_state(w, slot, state), ...); }, priors_);
  const auto replay = algo::replay_to_bytes(replay_);
  w.add_bytes("replay", replay);
  w.add_json("state", state);
}

template <class E, class PolicySpec, Stage1Method... Methods>
requires TaskEnvironment<E> && ExpertEnvironment<E> && std::copy_constructible<E>
template <algo::StateReader C>
void Stage1<E, PolicySpec, Methods...>::load_state(const C& ck) {
  const nlohmann::json state = ck.read_json("state");
  auto pi_h = policy_.high().all_parameters(), pi_l = policy_.low().all_parameters();
  ck.load_parameters("pi_h", pi_h);
  ck.load_parameters("pi_l", pi_l);
  algo::load_adam(ck, "adam-pi", policy_opt_, policy_.parameters(), state);
  std::apply([&](auto&... slot) { (load_slot_state(ck, slot, state), ...); }, priors_);
  algo::replay_from_bytes(ck.read_bytes("replay"), replay_, "the saved replay");
  try {
    updates_ = state.at("updates").get<std::int64_t>();
    episodes_ = state.at("episodes").get<std::int64_t>();
    train_seconds_ = state.at("train_seconds").get<double>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("the saved training state is malformed: ") + e.what(), "stage 1 state");
  }
  rng_ = algo::rng_from_json(state.at("rng"), "stage 1 state");
  collect_rng_ = algo::rng_from_json(state.at("collect_rng"), "stage 1 state");
}

template <class E, class PolicySpec, Stage1Method... Methods>
requires TaskEnvironment<E> && ExpertEnvironment<E> && std::copy_constructible<E>
Stage1<E, PolicySpec, Methods...>::Stage1(const Stage1Config& config, E environment)
    : config_(checked(config)),
      environment_(std::move(environment)),
      rng_(config.seed, 0),
      collect_rng_(config.seed, 1),
      policy_opt_(nn::AdamConfig{.lr = config.lr}),
      replay_(static_cast<std::size_t>(config.replay_capacity)),
      horizon_(max_horizon(environment_)),
      batch_(horizon_, config.target_action_clip) {
  if constexpr (requires { HighIgf::depth; })
    check(config.high_depth == static_cast<std::int64_t>(HighIgf::depth),
          "Stage1Config: high_depth " + std::to_string(config.high_depth) +
              " is not the policy's compile-time pi^H depth " + std::to_string(HighIgf::depth));
  Rng init(config.seed, 2);
  ModuleConfig high = module(config.high_hidden), low = module(config.low_hidden, true);
  high.drop_validity_flags = low.drop_validity_flags = config.policy_validity_flags == "drop";
  policy_ = Policy(high, low, init, "pi");
  std::apply([&](auto&... slot) { (init_slot(slot, init), ...); }, priors_);
  batch_.template add_input<HighIgf>();
  batch_.template add_input<LowIgf>();
  std::apply([&](auto&... slot) { (register_inputs(slot), ...); }, priors_);
  episode_.reserve(horizon_);
}

template <class E, class PolicySpec, Stage1Method... Methods>
requires TaskEnvironment<E> && ExpertEnvironment<E> && std::copy_constructible<E>
void Stage1<E, PolicySpec, Methods...>::collect(std::int64_t n) {
  const auto tasks = E::source_tasks();
  for (std::int64_t i = 0; i < n; ++i) {
    const auto& task = tasks[static_cast<std::size_t>(collect_rng_.below(tasks.size()))];
    run_episode(task, Mode::dagger, collect_rng_, &episode_);
    replay_.add(episode_);
    ++episodes_;
  }
}

template <class E, class PolicySpec, Stage1Method... Methods>
requires TaskEnvironment<E> && ExpertEnvironment<E> && std::copy_constructible<E>
const Stage1Losses& Stage1<E, PolicySpec, Methods...>::update() {
  sample_.resize(static_cast<std::size_t>(config_.batch_episodes));
  replay_.sample(sample_, rng_);
  batch_.assemble(replay_, sample_);
  policy_pass(true, rng_);
  prior_pass(true, rng_);
  ++updates_;
  return losses_;
}

template <class E, class PolicySpec, Stage1Method... Methods>
requires TaskEnvironment<E> && ExpertEnvironment<E> && std::copy_constructible<E>
void Stage1<E, PolicySpec, Methods...>::train(const Callback& callback,
                                              const Checkpoint& checkpoint) {
  const auto start = std::chrono::steady_clock::now();
  const double seconds_before = train_seconds_;
  const std::int64_t total = config_.total_updates();
  if (episodes_ < config_.warmup_episodes) collect(config_.warmup_episodes - episodes_);
  while (episodes_ < config_.episodes) {
    const std::int64_t first = updates_;
    collect(std::min<std::int64_t>(config_.episodes_per_iteration, config_.episodes - episodes_));
    for (std::int64_t u = 0; u < config_.updates_per_iteration; ++u) {
      update();
      if (callback && (updates_ % config_.log_every == 0 || updates_ == total)) {
        Stage1Progress p;
        p.update = updates_;
        p.total_updates = total;
        p.episodes = episodes_;
        p.seconds = seconds_before + seconds_since(start);
        p.losses = &losses_;
        callback(p);
      }
    }
    const std::int64_t every = config_.checkpoint_every;
    if (checkpoint && every > 0 &&
        (updates_ / every != first / every || episodes_ >= config_.episodes)) {
      train_seconds_ = seconds_before + seconds_since(start);
      checkpoint();
    }
  }
  train_seconds_ = seconds_before + seconds_since(start);
}

template <class E, class PolicySpec, Stage1Method... Methods>
requires TaskEnvironment<E> && ExpertEnvironment<E> && std::copy_constructible<E> Stage1Result
Stage1<E, PolicySpec, Methods...>::evaluate() {
  Stage1Result r;
  const std::size_t n =
      std::min<std::size_t>(static_cast<std::size_t>(config_.kl_eval_episodes), replay_.size());
  check(n > 0, "Stage1::evaluate needs collected episodes");
  std::vector<double> kl(num_priors, 0.0);
  double nll = 0, steps = 0;
  Rng eval_rng(config_.seed, 3);
  const std::size_t chunk = static_cast<std::size_t>(config_.batch_episodes);
  for (std::size_t first = 0; first < n; first += chunk) {
    sample_.resize(std::min(n, first + chunk) - first);
    replay_.sample(sample_, eval_rng);
    batch_.assemble(replay_, sample_);
    const double w = static_cast<double>(batch_.steps());
    policy_pass(false, eval_rng);
    prior_pass(false, eval_rng);
    nll += w * losses_.nll;
    for (std::size_t i = 0; i < num_priors; ++i) kl[i] += w * losses_.prior_kl[i];
    steps += w;
  }
  r.final_nll = nll / steps;
  const auto names = prior_names();
  const auto levels = prior_levels();
  for (std::size_t i = 0; i < num_priors; ++i)
    r.priors.push_back(
        {std::string(names[i]), levels[i], kl[i] / steps, losses_.mask_entropy_log10[i]});

  ReturnStats pol, expert, rnd;
  Rng roll(config_.seed, 4);
  for (const auto& task : E::source_tasks()) {
    ReturnStats task_pol, task_expert;
    std::map<std::string, std::int64_t> failures;
    for (std::int64_t e = 0; e < config_.eval_episodes_per_task; ++e) {
      std::string cause;
      const RolloutResult p = run_episode(task, Mode::deterministic, roll, nullptr, &cause);
      if (!p.success && !cause.empty()) ++failures[cause];
      const RolloutResult x = run_episode(task, Mode::expert, roll, nullptr);
      pol.add(p);
      task_pol.add(p);
      expert.add(x);
      task_expert.add(x);
      rnd.add(run_episode(task, Mode::random, roll, nullptr));
    }
    std::string name;
    if constexpr (requires { E::task_name(task); }) {
      name = E::task_name(task);
    } else {
      name = "source-" + std::to_string(static_cast<std::size_t>(task.id));
    }
    r.source_tasks.push_back({std::move(name), task_pol.mean(), task_pol.success_rate(),
                              task_expert.mean(), task_expert.success_rate(), std::move(failures)});
  }
  r.policy_return_mean = pol.mean();
  r.policy_success_rate = pol.success_rate();
  r.expert_return_mean = expert.mean();
  r.expert_success_rate = expert.success_rate();
  r.random_return_mean = rnd.mean();
  r.updates = updates_;
  r.episodes = episodes_;
  r.train_seconds = train_seconds_;
  return r;
}

template <class E, class PolicySpec, Stage1Method... Methods>
requires TaskEnvironment<E> && ExpertEnvironment<E> && std::copy_constructible<E> RolloutResult
Stage1<E, PolicySpec, Methods...>::run_episode(const typename E::Task& task, Mode mode, Rng& rng,
                                               data::Episode<E>* record,
                                               std::string* failure_cause) {
  E env = environment_;
  env.set_task(task);
  data::Episode<E>& ep = record ? *record : scratch_;
  ep.clear();
  ep.observations.push_back(env.reset(rng));
  ep.task = task_features(env);
  ep.task_id = task.id;
  RolloutResult r;
  const std::size_t horizon = static_cast<std::size_t>(env.horizon());
  while (r.length < horizon) {
    Action a{};
    Action target{};
    if (mode == Mode::expert || mode == Mode::dagger) target = env.expert_action(rng);
    const bool use_pi = mode == Mode::deterministic ||
                        (mode == Mode::dagger && rng.uniform() < config_.dagger_rate);
    if (use_pi) {
      a = policy_action(ep, mode == Mode::deterministic, rng);
    } else if (mode == Mode::random) {
      a = uniform_policy<E>()(ep.observations.back(), rng);
    } else {
      a = target;
    }
    ep.actions.push_back(a);
    ep.targets.push_back(target);
    const auto s = env.step(a);
    ep.observations.push_back(s.observation);
    r.ret += static_cast<double>(s.reward);
    ++r.length;
    if (s.done()) {
      r.terminated = s.terminated;
      r.truncated = s.truncated;
      break;
    }
  }
  r.success = success_of(env);
  if constexpr (requires(const E& e) { std::string(e.failure_cause()); })
    if (failure_cause) *failure_cause = std::string(env.failure_cause());
  ep.ret = r.ret;
  ep.success = r.success;
  return r;
}

template <class E, class PolicySpec, Stage1Method... Methods>
requires TaskEnvironment<E> && ExpertEnvironment<E> && std::copy_constructible<E>
auto Stage1<E, PolicySpec, Methods...>::policy_action(const data::Episode<E>& ep,
                                                      bool deterministic, Rng& rng) -> Action {
  const std::size_t t = ep.actions.size();
  xh1_.resize(1, static_cast<Index>(igf::input_size_v<HighIgf, E>));
  xl1_.resize(1, static_cast<Index>(igf::input_size_v<LowIgf, E>));
  igf::Input<HighIgf, E>::write(
      t, ep.observations, ep.actions, ep.task,
      std::span<Real>(xh1_.data(), static_cast<std::size_t>(xh1_.size())));
  igf::Input<LowIgf, E>::write(t, ep.observations, ep.actions, ep.task,
                               std::span<Real>(xl1_.data(), static_cast<std::size_t>(xl1_.size())));
  std::array<Real, E::action_dim> u{};
  policy_.act(xh1_, xl1_, deterministic, rng, act_ws_, std::span<Real>(u));
  return ActionMap<E>::to_env(std::span<const Real>(u));
}

template <class E, class PolicySpec, Stage1Method... Methods>
requires TaskEnvironment<E> && ExpertEnvironment<E> && std::copy_constructible<E>
void Stage1<E, PolicySpec, Methods...>::policy_pass(bool train, Rng& rng) {
  const MatrixR& valid = batch_.valid();
  const Index n = batch_.rows();
  const Tanh& dist = policy_.distribution();
  auto params = policy_.parameters();
  if (train) nn::zero_grad(params);
  tape_.clear();
  auto& t = tape_;
  const auto logits = policy_.high().forward(t, batch_.template input<HighIgf>());
  const auto heads = policy_.low().forward(t, batch_.template input<LowIgf>());
  const auto u = policy_detail::view(t, batch_.targets());
  const auto logp = mixture_log_prob(dist, logits, heads, u);
  const auto nll = -ad::masked_mean(logp, valid);
  // KL(pi^H || uniform) = sum_z q log q + log K, exact.
  const auto logq = ad::log_softmax_rows(logits);
  const auto q = ad::exp(logq);
  const auto kl_z = ad::masked_mean(ad::row_sum(q * logq), valid) + math::log(Real(K));
  // KL(pi^L(.|z) || uniform on [-1, 1]^d) = E[log pi^L(a|z)] + d log 2, one reparameterised
  // draw per latent, weighted by pi^H(z|x).
  fill_normal(eps_, n, K * d, rng);
  eps_const_ = (eps_.array().square() * Real(-0.5) - math::half_log_2pi<Real>).matrix();
  const auto ls = dist.clip_log_std(heads.log_std);
  const auto uz = heads.mean + ad::exp(ls) * policy_detail::view(t, eps_);
  const auto log_dtanh =
      (uz + ad::softplus(uz * Real(-2))) * Real(-2) + Real(2 * std::numbers::ln2);
  const auto lp = policy_detail::view(t, eps_const_) - ls - log_dtanh;  // n x K d
  ad::Var<Real> lpz = lp;
  if constexpr (d > 1) {
    std::vector<ad::Var<Real>> cols;
    for (Index z = 0; z < K; ++z) cols.push_back(ad::row_sum(ad::slice_cols(lp, z * d, d)));
    lpz = ad::concat_cols(cols);
  }
  const auto kl_a = ad::masked_mean(ad::row_sum(q * lpz), valid) + Real(d * std::numbers::ln2);
  const auto loss =
      nll * Real(config_.beta_e) + kl_z * Real(config_.beta_z_u) + kl_a * Real(config_.beta_a_u);
  losses_.nll = nll.value()(0, 0);
  losses_.kl_z_u = kl_z.value()(0, 0);
  losses_.kl_a_u = kl_a.value()(0, 0);
  // pi's values for the priors (gradients stop here).
  pi_logits_ = logits.value();
  pi_mean_ = heads.mean.value();
  pi_log_std_ = heads.log_std.value();
  if (train) {
    t.backward(loss);
    algo::check_finite("pi",
                       {{"nll", losses_.nll},
                        {"kl_z_u", losses_.kl_z_u},
                        {"kl_a_u", losses_.kl_a_u},
                        {"loss", loss.value()(0, 0)},
                        {"gradient norm", clipped_grad_norm(params)}},
                       step_name());
    policy_opt_.step(params, tape_.gemm_workspace());
  }
}

template <class E, class PolicySpec, Stage1Method... Methods>
requires TaskEnvironment<E> && ExpertEnvironment<E> && std::copy_constructible<E>
void Stage1<E, PolicySpec, Methods...>::sample_policy_actions(Rng& rng) {
  const Index n = pi_logits_.rows();
  const Tanh& dist = policy_.distribution();
  pi_weights_ = ad::eval::softmax_rows(pi_logits_);
  pi_logp_weighted_.setZero(n, 1);
  uz_.resize(static_cast<std::size_t>(K));
  for (Index z = 0; z < K; ++z) {
    MatrixR& u = uz_[static_cast<std::size_t>(z)];
    fill_normal(u, n, d, rng);
    for (Index i = 0; i < n; ++i)
      for (Index j = 0; j < d; ++j)
        u(i, j) = pi_mean_(i, z * d + j) +
                  math::exp(dist.clip_log_std(pi_log_std_(i, z * d + j))) * u(i, j);
    const MatrixR logp = mixture_log_prob<Real>(dist, pi_logits_, pi_mean_, pi_log_std_, u);
    pi_logp_weighted_.array() += pi_weights_.col(z).array() * logp.array();
  }
}

template <class E, class PolicySpec, Stage1Method... Methods>
requires TaskEnvironment<E> && ExpertEnvironment<E> && std::copy_constructible<E>
void Stage1<E, PolicySpec, Methods...>::prior_pass(bool train, Rng& rng) {
  if constexpr (any_action_level) sample_policy_actions(rng);
  prior_tape_.clear();
  losses_.prior_kl.assign(num_priors, 0.0);
  losses_.mask_entropy_log10.assign(num_priors, 0.0);
  ad::Var<Real> total;
  std::size_t i = 0;
  std::apply([&](auto&... slot) { (prior_loss(slot, train, i++, total), ...); }, priors_);
  if (!train) return;
  prior_tape_.backward(total);
  i = 0;
  std::apply([&](auto&... slot) { (prior_step(slot, i++), ...); }, priors_);
}

}  // namespace apes
