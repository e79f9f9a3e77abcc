// `apes transfer`: stage 2, KL-regularised transfer RL of one method on a transfer task of
// CorridorMaze or Stack (section 4, appendix A.3, D.3), reusing the modules of a stage-1 run.
//
//   apes transfer --env corridor --task sparse-2|semi-sparse-4 --method NAME [--from BCDIR]
//                 --preset quick|paper|smoke --seed S --out DIR [--config FILE] [--set k=v ...]
//                 [--resume]
//   apes transfer --env stack --task blocks-4 --method NAME [--from BCDIR] ...
//
// The body is transfer_impl.hpp's run_transfer_on<E, D>; --env stack goes to run_transfer_stack
// (transfer_stack.cpp, the only translation unit of `apes transfer` that includes Bullet).
//
// Writes DIR/config.json (every hyperparameter used) and DIR/run.json (the method, the task and
// the stage-1 run), DIR/metrics.csv (one row every log_every env steps, flushed as it trains),
// DIR/state/ (the training state every checkpoint_every env steps, for --resume: resume.hpp),
// DIR/checkpoint/ and, last, DIR/result.json; shows progress and prints the result beside the
// paper's.
#include <CLI/CLI.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "apes/env/corridor_maze.hpp"
#include "apes/methods.hpp"
#include "command.hpp"
#include "environments.hpp"
#include "stages.hpp"
#include "transfer_impl.hpp"

namespace apes::cli {
namespace {

// The paper's Table 2 (CorridorMaze and Stack columns) and Table 3 (CorridorMaze only): mean and
// std over 7 seeds.
struct PaperResult {
  std::string_view method, task;
  double mean, std;
};
constexpr PaperResult kPaper[] = {{"apes", "sparse-2", 0.92, 0.04},
                                  {"apes", "semi-sparse-4", 7.03, 0.06},
                                  {"apes", "blocks-4", 3.36, 0.12},
                                  {"apes-h20", "sparse-2", 0.15, 0.07},
                                  {"apes-h20", "semi-sparse-4", 3.79, 0.14},
                                  {"apes-h20", "blocks-4", 1.10, 0.31},
                                  {"apes-h10", "sparse-2", 0.25, 0.07},
                                  {"apes-h10", "semi-sparse-4", 4.12, 0.41},
                                  {"apes-h10", "blocks-4", 1.25, 0.19},
                                  {"apes-h1", "sparse-2", 0.80, 0.02},
                                  {"apes-h1", "semi-sparse-4", 6.33, 0.13},
                                  {"apes-h1", "blocks-4", 3.13, 0.09},
                                  {"apes-s", "sparse-2", 0.00, 0.00},
                                  {"apes-s", "semi-sparse-4", 2.96, 0.32},
                                  {"apes-s", "blocks-4", 2.05, 0.11},
                                  {"apes-no-prior", "sparse-2", 0.00, 0.00},
                                  {"apes-no-prior", "semi-sparse-4", 2.30, 0.11},
                                  {"apes-no-prior", "blocks-4", 0.00, 0.00},
                                  {"hier-rec-sac", "sparse-2", 0.00, 0.00},
                                  {"hier-rec-sac", "semi-sparse-4", 0.07, 0.02},
                                  {"hier-rec-sac", "blocks-4", 0.01, 0.00},
                                  {"rec-sac", "sparse-2", 0.00, 0.00},
                                  {"rec-sac", "semi-sparse-4", 0.08, 0.01},
                                  {"rec-sac", "blocks-4", 0.01, 0.00},
                                  {"apes-h1-kl-a", "sparse-2", 0.75, 0.07},
                                  {"apes-h1-kl-a", "semi-sparse-4", 5.65, 0.13},
                                  {"apes-h1-flat", "sparse-2", 0.06, 0.03},
                                  {"apes-h1-flat", "semi-sparse-4", 4.42, 0.41}};

void setup_transfer(CLI::App& app, Outcome& outcome) {
  CLI::App* cmd = app.add_subcommand(
      "transfer", "Stage 2: transfer RL of one method, reusing a stage-1 run's modules.");
  auto opt = std::make_shared<TransferOptions>();
  cmd->add_option("--env", opt->env, "Environment: " + join(environment_names(true)))
      ->capture_default_str();
  cmd->add_option("--task", opt->task,
                  "Transfer task. corridor: sparse-2 (default) or semi-sparse-4; stack: blocks-4 "
                  "(default)");
  cmd->add_option("--method", opt->method, "Method: " + join(methods::names(methods::All{})))
      ->capture_default_str();
  cmd->add_option("--from", opt->from, "The stage-1 run directory (apes bc --out)");
  cmd->add_option("--preset", opt->preset, "Hyperparameter preset: quick, paper or smoke")
      ->capture_default_str();
  cmd->add_option("--seed", opt->seed, "Seed of every random number (overrides the config's)")
      ->check(whole_number())
      ->each([opt](const std::string&) { opt->seed_given = true; });
  cmd->add_option("--out", opt->out, "Output directory")->required();
  cmd->add_flag("--pretrained-high-level", opt->pretrained_high_level,
                "Start pi^H from the stage-1 run's pi^H and train it (Table 5, covariate shift)");
  cmd->add_option("--config", opt->config, "JSON file overlaid on the preset (strict keys)");
  cmd->add_option("--set", opt->overrides, "Override one key: --set q_lr=1e-4 (repeatable)");
  cmd->add_option("--env-set", opt->env_sets,
                  "Set one of the environment's settings: --env-set friction=0.8 (stack; "
                  "repeatable; recorded in DIR/run.json)");
  cmd->add_flag("--resume", opt->resume,
                "Continue the interrupted run in DIR from its last training state (give the "
                "run's original options; the result is bit-identical to an uninterrupted run)");
  cmd->add_flag("--overwrite", opt->overwrite,
                "Replace the stage-2 run in DIR (it stays until the new run has written its first "
                "training state). Without it, DIR must be new or empty");
  // Testing only (hidden): poison a critic weight with NaN right after the first training-state
  // checkpoint at or after this env step, to exercise the numerical-fault stop.
  cmd->add_option("--inject-nan", opt->inject_nan)->group("");
  cmd->footer(
      "Examples:\n"
      "  apes bc --env corridor --preset quick --seed 0 --out runs/bc\n"
      "  apes transfer --env corridor --task sparse-2 --method apes --from runs/bc "
      "--preset quick --seed 0 --out runs/apes-s2\n"
      "  apes transfer --task semi-sparse-4 --method rec-sac --preset quick --out runs/rs\n"
      "  apes transfer --env stack --task blocks-4 --method apes --from runs/bc-stack "
      "--preset quick --out runs/apes-b4\n"
      "  (an interrupted run: the same command with --resume)\n"
      "Writes DIR/config.json, DIR/run.json, DIR/metrics.csv, DIR/state/, DIR/checkpoint/ and,\n"
      "last, DIR/result.json.");
  cmd->callback([opt, &outcome] {
    run("transfer", outcome, [&] {
      run_transfer(*opt);
      return 0;
    });
  });
}

const Registration register_transfer{"transfer", 30, &setup_transfer};

}  // namespace

#ifndef APES_CLI_WITH_STACK
nlohmann::json run_transfer_stack(const TransferOptions&) { no_stack_domain(); }
#endif

bool paper_result(const std::string& method, const std::string& task, double& mean, double& std) {
  for (const auto& r : kPaper) {
    if (method != r.method || task != r.task) continue;
    mean = r.mean;
    std = r.std;
    return true;
  }
  return false;
}

nlohmann::json run_transfer(const TransferOptions& o) {
  TransferOptions t = o;
  if (t.task.empty()) t.task = default_transfer_task(t.env);
  const CommandEnvironment* e = find_environment(t.env);
  if (e == nullptr || !e->stages) no_stages("stage 2", t.env);
  if (t.env == kStackName) return run_transfer_stack(t);
  return run_transfer_on<CorridorMaze<>, paper::kCorridorDepth>(t);
}

}  // namespace apes::cli
