// `apes expert`: evaluates an environment's scripted expert (the demonstrator of stage 1).
//
//   apes expert --env corridor --task sparse-2 --episodes 100 [--seed S] [--json]
//   apes expert --env stack --task blocks-4 --episodes 100 [--out DIR]
//
// Prints the return mean and standard deviation (population, ddof = 0) and the success rate;
// with --json one object with keys env, task, episodes, seed, return_mean, return_std,
// success_rate (null for an environment without a success test) and length_mean, and for Stack
// also outcomes and outcome_rates (episodes by outcome: success, or the cause of the failure,
// include/apes/stack/failure.hpp); with --out DIR the same object is also written to
// DIR/result.json. --noise SIGMA sets the Stack expert's action noise (default StackConfig's).
#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "command.hpp"
#include "environments.hpp"
#include "expert.hpp"

namespace apes::cli {

#ifndef APES_CLI_WITH_STACK
int evaluate_stack_expert(const ExpertOptions&) { no_stack_domain(); }
#endif

namespace {

void setup_expert(CLI::App& app, Outcome& outcome) {
  CLI::App* cmd = app.add_subcommand(
      "expert", "Evaluate an environment's scripted expert: return mean and std, success rate.");
  auto opt = std::make_shared<ExpertOptions>();
  cmd->add_option("--env", opt->env, "Environment: " + join(environment_names()))
      ->capture_default_str();
  cmd->add_option("--task", opt->task,
                  "Task. corridor: sparse-2 (default), semi-sparse-4, or source (a uniformly "
                  "drawn source task, an ordered pair of corridors, each episode). "
                  "pendulum: none (default). stack: blocks-4 (default), source, or one source "
                  "task by name (" +
                      join(kStackSourceTaskNames) + ")");
  cmd->add_option("--episodes", opt->episodes, "Number of episodes")
      ->check(whole_number())
      ->check(CLI::Range(std::size_t{1}, std::size_t{1000000000}))
      ->capture_default_str();
  cmd->add_option("--seed", opt->seed, "Random seed (the expert's draws and initial states)")
      ->check(whole_number())
      ->capture_default_str();
  cmd->add_flag("--json", opt->json,
                "Print one JSON object (env, task, episodes, seed, return_mean, return_std, "
                "success_rate, length_mean; for stack also outcomes and outcome_rates: episodes "
                "by success or cause of failure) instead of text");
  cmd->add_option("--out", opt->out, "Also write that JSON object to DIR/result.json");
  cmd->add_option("--noise", opt->noise,
                  "stack only: the expert's action noise std per motion dimension (default the "
                  "environment's, StackConfig::expert_noise)")
      ->check(CLI::Range(0.0, 10.0));
  cmd->footer(
      "Examples:\n"
      "  apes expert --env corridor --task sparse-2 --episodes 100\n"
      "  apes expert --env corridor --task semi-sparse-4 --json\n"
      "  apes expert --env pendulum --episodes 20 --seed 3\n"
      "  apes expert --env stack --task blocks-4 --episodes 100\n"
      "The corridor expert samples uniformly inside the bin of the optimal move (appendix "
      "C.1);\nthe pendulum expert is an energy-based swing-up with a PD controller near the "
      "top;\nthe stack expert is appendix C.2's six-segment pick-and-place controller with "
      "Gaussian\naction noise (std 0.1 unless --noise, docs/stack.md); --json's outcomes count "
      "the stack\nepisodes by success or cause of failure.");
  cmd->callback([opt, &outcome] {
    run("expert", outcome, [&] {
      if (opt->env == kStackName) return evaluate_stack_expert(*opt);
      if (opt->noise) throw UsageError("--noise applies to --env stack only");
      return with_environment(opt->env, [&](auto& env) { return evaluate_expert(env, *opt); });
    });
  });
}

const Registration register_expert{"expert", 10, &setup_expert};

}  // namespace
}  // namespace apes::cli
