// `apes expert`: evaluates an environment's scripted expert (the demonstrator of stage 1).
//
//   apes expert --env corridor --task sparse-2 --episodes 100 [--seed S] [--json]
//
// Prints the return mean and standard deviation (population, ddof = 0) and the success rate;
// with --json one object with keys env, task, episodes, seed, return_mean, return_std,
// success_rate (null for an environment without a success test) and length_mean.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "apes/core.hpp"
#include "apes/env.hpp"
#include "command.hpp"
#include "environments.hpp"

namespace apes::cli {
namespace {

struct ExpertOptions {
  std::string env = "corridor";
  std::string task;
  std::size_t episodes = 100;
  std::uint64_t seed = 0;
  bool json = false;
};

template <Environment E>
int evaluate_expert(E& env, const ExpertOptions& o) {
  if constexpr (!ExpertEnvironment<E>) {
    throw UsageError("environment '" + o.env + "' has no scripted expert");
  } else {
    const std::string task = resolve_task<E>(o.task, o.env);
    Rng rng(o.seed);
    ReturnStats stats;
    for (std::size_t i = 0; i < o.episodes; ++i) {
      select_task(env, task, rng);
      stats.add(rollout(env, expert_policy(env), rng));
    }
    if (o.json) {
      nlohmann::json j;
      j["env"] = o.env;
      j["task"] = task;
      j["episodes"] = o.episodes;
      j["seed"] = o.seed;
      j["return_mean"] = stats.mean();
      j["return_std"] = stats.stddev();
      if constexpr (HasSuccess<E>) {
        j["success_rate"] = stats.success_rate();
      } else {
        j["success_rate"] = nullptr;
      }
      j["length_mean"] = stats.mean_length();
      std::printf("%s\n", j.dump().c_str());
    } else {
      std::printf("expert on %s / %s: %zu episodes, seed %llu\n", o.env.c_str(), task.c_str(),
                  o.episodes, static_cast<unsigned long long>(o.seed));
      std::printf("  return        mean %.4f   std %.4f\n", stats.mean(), stats.stddev());
      if constexpr (HasSuccess<E>) {
        std::printf("  success rate  %.4f\n", stats.success_rate());
      } else {
        std::printf("  success rate  n/a (%s has no success test)\n", o.env.c_str());
      }
      std::printf("  length        mean %.2f steps\n", stats.mean_length());
    }
    return 0;
  }
}

void setup_expert(CLI::App& app, Outcome& outcome) {
  CLI::App* cmd = app.add_subcommand(
      "expert", "Evaluate an environment's scripted expert: return mean and std, success rate.");
  auto opt = std::make_shared<ExpertOptions>();
  cmd->add_option("--env", opt->env, "Environment: " + join(kEnvironmentNames))
      ->capture_default_str();
  cmd->add_option("--task", opt->task,
                  "Task. corridor: sparse-2 (default), semi-sparse-4, or source (a uniformly "
                  "drawn source task, an ordered pair of corridors, each episode). "
                  "pendulum: none (default)");
  cmd->add_option("--episodes", opt->episodes, "Number of episodes")
      ->check(CLI::Range(std::size_t{1}, std::size_t{1000000000}))
      ->capture_default_str();
  cmd->add_option("--seed", opt->seed, "Random seed (the expert's draws and initial states)")
      ->capture_default_str();
  cmd->add_flag("--json", opt->json,
                "Print one JSON object (env, task, episodes, seed, return_mean, return_std, "
                "success_rate, length_mean) instead of text");
  cmd->footer(
      "Examples:\n"
      "  apes expert --env corridor --task sparse-2 --episodes 100\n"
      "  apes expert --env corridor --task semi-sparse-4 --json\n"
      "  apes expert --env pendulum --episodes 20 --seed 3\n"
      "The corridor expert samples uniformly inside the bin of the optimal move (appendix "
      "C.1);\nthe pendulum expert is an energy-based swing-up with a PD controller near the "
      "top.");
  cmd->callback([opt, &outcome] {
    run("expert", outcome, [&] {
      return with_environment(opt->env, [&](auto& env) { return evaluate_expert(env, *opt); });
    });
  });
}

const Registration register_expert{"expert", 10, &setup_expert};

}  // namespace
}  // namespace apes::cli
