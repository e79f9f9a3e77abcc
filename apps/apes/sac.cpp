// `apes sac`: plain SAC (RecSac with history depth 0) on Pendulum, issue 5's RL-core check.
//
//   apes sac --env pendulum --steps 10000 --seed S --out DIR [--eval-every N] [--eval-episodes K]
//
// Trains with algo::pendulum_sac_config() (two hidden layers of 64, batch 100, 100 random
// warm-up steps, one critic and one actor update per env step, Adam 3e-4, tau 5e-3, gamma
// 0.99, target entropy -|A|), evaluates K deterministic episodes every N env steps and at the
// end, and writes DIR/result.json: method, env, seed, env_steps, updates, wall_seconds (training
// only), return_mean and return_std of the final evaluation, eval_episodes, alpha, curve
// [[env_steps, return_mean], ...] and the config used.
#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "apes/algo/sac.hpp"
#include "apes/core.hpp"
#include "apes/env.hpp"
#include "apes/io/json_file.hpp"
#include "command.hpp"

namespace apes::cli {
namespace {

struct SacOptions {
  std::string env = "pendulum";
  std::size_t steps = 10000;
  std::uint64_t seed = 0;
  std::string out;
  std::size_t eval_every = 1000;
  std::size_t eval_episodes = 10;
  bool quiet = false;
};

nlohmann::json config_json(const algo::SacConfig& c) {
  nlohmann::json j;
  j["hidden"] = c.hidden;
  j["actor_lr"] = c.actor_lr;
  j["critic_lr"] = c.critic_lr;
  j["alpha_lr"] = c.alpha_lr;
  j["tau"] = c.tau;
  j["gamma"] = c.gamma;
  j["initial_alpha"] = c.initial_alpha;
  j["batch"] = c.batch;
  j["warmup"] = c.warmup;
  j["updates_per_step"] = c.updates_per_step;
  j["replay_capacity"] = c.replay_capacity;
  return j;
}

int run_sac(const SacOptions& o) {
  if (o.env != "pendulum")
    throw UsageError("apes sac runs on --env pendulum only (got '" + o.env +
                     "'); CorridorMaze's stage 2 is not built yet (docs/stage2.md)");
  if (o.out.empty()) throw UsageError("--out DIR is required");
  const std::filesystem::path out(o.out);  // threads: `apes --threads N`, default 1
  std::filesystem::create_directories(out);

  const algo::SacConfig cfg = algo::pendulum_sac_config();
  Rng rng(o.seed);
  Pendulum env, eval_env;
  algo::Sac<Pendulum> sac(cfg, rng);
  Rng eval_rng(o.seed, 1);
  nlohmann::json curve = nlohmann::json::array();
  double train_seconds = 0;
  auto t0 = std::chrono::steady_clock::now();
  auto eval = [&](std::size_t step) {
    train_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const ReturnStats s = sac.evaluate(eval_env, o.eval_episodes, eval_rng);
    curve.push_back({step, s.mean()});
    if (!o.quiet)
      std::printf("  step %7zu  return %9.2f +- %7.2f  alpha %.4f  (%.2f s)\n", step, s.mean(),
                  s.stddev(), sac.alpha(), train_seconds);
    t0 = std::chrono::steady_clock::now();
    return s;
  };
  sac.train(env, o.steps, rng, [&](std::size_t step) {
    if (o.eval_every > 0 && step % o.eval_every == 0 && step != o.steps) eval(step);
  });
  const ReturnStats final_stats = eval(o.steps);

  nlohmann::json r;
  r["method"] = "rec-sac";
  r["history_depth"] = 0;
  r["env"] = o.env;
  r["seed"] = o.seed;
  r["env_steps"] = sac.env_steps();
  r["updates"] = sac.updates();
  r["wall_seconds"] = train_seconds;
  r["return_mean"] = final_stats.mean();
  r["return_std"] = final_stats.stddev();
  r["eval_episodes"] = o.eval_episodes;
  r["alpha"] = sac.alpha();
  r["curve"] = curve;
  r["config"] = config_json(cfg);
  io::write_json(out / "result.json", r);
  std::printf(
      "sac on %s: %zu env steps, %zu updates, %.2f s; return %.2f +- %.2f over %zu "
      "deterministic episodes -> %s\n",
      o.env.c_str(), sac.env_steps(), sac.updates(), train_seconds, final_stats.mean(),
      final_stats.stddev(), o.eval_episodes, (out / "result.json").string().c_str());
  return 0;
}

void setup_sac(CLI::App& app, Outcome& outcome) {
  CLI::App* cmd = app.add_subcommand(
      "sac", "Train plain SAC (RecSac with history depth 0) on Pendulum and write result.json.");
  auto opt = std::make_shared<SacOptions>();
  cmd->add_option("--env", opt->env, "Environment: pendulum")->capture_default_str();
  cmd->add_option("--steps", opt->steps, "Environment steps")
      ->check(whole_number())
      ->check(CLI::Range(std::size_t{1}, std::size_t{100000000}))
      ->capture_default_str();
  cmd->add_option("--seed", opt->seed, "Random seed")->check(whole_number())->capture_default_str();
  cmd->add_option("--out", opt->out, "Output directory (created); result.json goes there")
      ->required();
  cmd->add_option("--eval-every", opt->eval_every,
                  "Evaluate every N env steps for the curve (0: only at the end)")
      ->check(whole_number(100000000))
      ->capture_default_str();
  cmd->add_option("--eval-episodes", opt->eval_episodes, "Deterministic evaluation episodes")
      ->check(whole_number())
      ->check(CLI::Range(std::size_t{1}, std::size_t{100000}))
      ->capture_default_str();
  cmd->add_flag("--quiet", opt->quiet, "Print only the final line");
  cmd->footer(
      "Example:\n"
      "  apes sac --env pendulum --steps 10000 --seed 0 --out runs/sac-pendulum-0\n"
      "Issue 5's check: 10,000 steps reach a mean deterministic return >= -200 over 10 "
      "episodes.");
  cmd->callback([opt, &outcome] { run("sac", outcome, [&] { return run_sac(*opt); }); });
}

const Registration register_sac{"sac", 40, &setup_sac};

}  // namespace
}  // namespace apes::cli
