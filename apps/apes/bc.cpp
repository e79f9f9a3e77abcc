// `apes bc`: stage 1, variational behavioural cloning with DAgger, training the policy and every
// prior of the ablation in one run (section 4.1, appendix A).
//
//   apes bc --env corridor|stack --preset quick|paper|smoke --seed S --out DIR [--config FILE]
//           [--set key=value ...] [--resume]
//
// The body is bc_impl.hpp's run_bc_on<E, D>; --env stack goes to run_bc_stack (bc_stack.cpp, the
// only translation unit of `apes bc` that includes Bullet).
//
// Writes DIR/config.json (every hyperparameter used), DIR/state/ (the training state every
// checkpoint_every updates, for --resume: resume.hpp), DIR/checkpoint/ (pi_h, pi_l and every prior
// in nn's checked parameter format), DIR/attention.json (the APES mask per flattened input
// dimension) and, last, DIR/result.json; shows progress while training and prints a result table.
#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "apes/env/corridor_maze.hpp"
#include "apes/methods.hpp"
#include "bc_impl.hpp"
#include "command.hpp"
#include "environments.hpp"
#include "stages.hpp"

namespace apes::cli {

#ifndef APES_CLI_WITH_STACK
int run_bc_stack(const BcOptions&) { no_stack_domain(); }
#endif

int run_bc(const BcOptions& o) {
  const CommandEnvironment* e = find_environment(o.env);
  if (e == nullptr || !e->stages) no_stages("stage 1", o.env);
  if (o.env == kStackName) return run_bc_stack(o);
  return run_bc_on<CorridorMaze<>, paper::kCorridorDepth>(o);
}

namespace {

void setup_bc(CLI::App& app, Outcome& outcome) {
  CLI::App* cmd = app.add_subcommand(
      "bc", "Stage 1: behavioural cloning with DAgger, training every prior at once.");
  auto opt = std::make_shared<BcOptions>();
  cmd->add_option("--env", opt->env, "Environment: " + join(environment_names(true)))
      ->capture_default_str();
  cmd->add_option("--preset", opt->preset, "Hyperparameter preset: quick, paper or smoke")
      ->capture_default_str();
  cmd->add_option("--seed", opt->seed, "Seed of every random number (overrides the config's)")
      ->check(whole_number())
      ->each([opt](const std::string&) { opt->seed_given = true; });
  cmd->add_option("--out", opt->out, "Output directory")->required();
  cmd->add_option("--config", opt->config,
                  "JSON file overlaid on the preset (strict keys; see DIR/config.json)");
  cmd->add_option("--set", opt->overrides, "Override one key: --set lr=1e-3 (repeatable)");
  cmd->add_option("--env-set", opt->env_sets,
                  "Set one of the environment's settings: --env-set expert_noise=0.2 (stack; "
                  "repeatable; recorded in DIR/env.json)");
  cmd->add_flag("--resume", opt->resume,
                "Continue the interrupted run in DIR from its last training state (give the "
                "run's original options; the result is bit-identical to an uninterrupted run)");
  cmd->add_flag("--overwrite", opt->overwrite,
                "Replace the stage-1 run in DIR (it stays until the new run has written its first "
                "training state). Without it, DIR must be new or empty");
  // Testing only (hidden): poison a weight of the APES prior with NaN right after the first
  // training-state checkpoint at or after this update, to exercise the numerical-fault stop.
  cmd->add_option("--inject-nan", opt->inject_nan)->group("");
  cmd->footer(
      "Examples:\n"
      "  apes bc --env corridor --preset quick --seed 0 --out runs/bc-quick\n"
      "  apes bc --env corridor --preset smoke --out /tmp/bc --set episodes=64\n"
      "  apes bc --env stack --preset quick --seed 0 --out runs/bc-stack\n"
      "  apes bc --env stack --preset quick --out runs/bc-stack-02 --env-set expert_noise=0.2\n"
      "  apes bc --env corridor --preset quick --seed 0 --out runs/bc-quick --resume\n"
      "Writes DIR/config.json, DIR/state/, DIR/checkpoint/, DIR/attention.json and, last,\n"
      "DIR/result.json.");
  cmd->callback([opt, &outcome] { run("bc", outcome, [&] { return run_bc(*opt); }); });
}

const Registration register_bc{"bc", 20, &setup_bc};

}  // namespace
}  // namespace apes::cli
