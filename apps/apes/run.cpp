// `apes run`: both stages end to end. One stage-1 run (apes bc) into DIR/bc serves every method
// given; each method's stage 2 (apes transfer) goes into DIR/<method>; a table compares them with
// the paper's Tables 2 and 3.
//
//   apes run --env corridor --task sparse-2 --method apes --method rec-sac --preset quick
//            --seed 0 --out DIR
//   apes run --env stack --task blocks-4 --method apes --preset quick --out DIR
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apes/io/json_file.hpp"
#include "apes/io/progress.hpp"
#include "apes/methods.hpp"
#include "command.hpp"
#include "environments.hpp"
#include "output.hpp"
#include "stages.hpp"

namespace apes::cli {
namespace {

struct RunOptions {
  std::string env = "corridor";
  std::string task;  // empty: the env's default (default_transfer_task)
  std::vector<std::string> methods;
  std::string preset = "quick";
  std::uint64_t seed = 0;
  std::string out;
  std::vector<std::string> env_sets;  // --env-set KEY=VALUE, for both stages
  bool overwrite = false;
};

/// How a stage continues in `folder`: a run of its kind there is reused when finished, continued
/// from its training state, or (stopped before its first state, or with --overwrite) replaced.
template <class Options>
void continue_or_replace(const std::filesystem::path& folder, RunKind kind, bool overwrite,
                         Options& stage) {
  const FolderContents c = inspect_folder(folder);
  if (c.what != FolderContents::What::run || c.kind != kind) return;  // new (or refused there)
  stage.overwrite = overwrite || (!c.finished && !c.has_state);
  stage.resume = !stage.overwrite;
}

/// Runs a stage; a stage that continues a run of other options (--resume's refusal, which names
/// the key) says how to replace it instead.
template <class Options, class Stage>
auto run_stage(const Options& stage, Stage&& body) {
  try {
    return body(stage);
  } catch (const UsageError& e) {
    if (!stage.resume) throw;
    throw InputError(std::string(e.what()) +
                         "; apes run: use another --out, or --overwrite to "
                         "replace the run",
                     stage.out);
  }
}

/// The stage-1 run in `bc` must be of this command's --env, --preset and --seed (a stage 2 built
/// on another one would be labelled with options it did not have).
void check_stage1_options(const std::filesystem::path& bc, const RunOptions& o) {
  const auto refuse = [&](const std::string& option, const std::string& has) {
    throw InputError("the stage-1 run there was made with " + option + " " + has + ", not " +
                         option + " " +
                         (option == "--seed"     ? std::to_string(o.seed)
                          : option == "--preset" ? o.preset
                                                 : o.env) +
                         ": use another --out, or --overwrite to replace both stages",
                     bc.string());
  };
  const nlohmann::json cfg = io::read_json(bc / "config.json");
  if (cfg.value("preset", "") != o.preset) refuse("--preset", cfg.value("preset", "?"));
  if (!cfg.contains("seed") || cfg["seed"] != o.seed)
    refuse("--seed", cfg.value("seed", nlohmann::json()).dump());
  if (std::filesystem::exists(bc / "result.json")) {
    const nlohmann::json r = io::read_json(bc / "result.json");
    if (r.value("env", o.env) != o.env) refuse("--env", r.value("env", "?"));
  }
}

int run_both(const RunOptions& o) {
  if (o.out.empty()) throw UsageError("--out DIR is required");
  const std::string task = o.task.empty() ? default_transfer_task(o.env) : o.task;
  std::vector<std::string> methods = o.methods;
  if (methods.empty()) methods = {"apes"};
  const auto valid = apes::methods::names(apes::methods::All{});
  for (const auto& m : methods) {
    bool ok = false;
    for (auto v : valid) ok = ok || v == m;
    if (!ok) throw UsageError("unknown method '" + m + "'; valid methods: " + join(valid));
  }
  const std::filesystem::path out(o.out);
  const std::filesystem::path bc = out / "bc";
  BcOptions b;
  b.env = o.env;
  b.preset = o.preset;
  b.seed = o.seed;
  b.seed_given = true;
  b.out = bc.string();
  b.env_sets = o.env_sets;
  continue_or_replace(bc, RunKind::stage1, o.overwrite, b);
  if (b.resume) {
    check_stage1_options(bc, o);
    std::fprintf(stderr, "stage 1: %s run in %s\n",
                 std::filesystem::exists(bc / "result.json") ? "reusing the finished"
                                                             : "continuing the interrupted",
                 bc.string().c_str());
  }
  if (const int code = run_stage(b, run_bc); code != 0) return code;
  std::vector<nlohmann::json> results;
  for (const auto& m : methods) {
    TransferOptions t;
    t.env = o.env;
    t.task = task;
    t.method = m;
    t.from = bc.string();
    t.preset = o.preset;
    t.seed = o.seed;
    t.seed_given = true;
    t.out = (out / m).string();
    t.env_sets = o.env_sets;
    t.quiet_table = true;
    continue_or_replace(out / m, RunKind::stage2, o.overwrite, t);
    results.push_back(run_stage(t, run_transfer));
  }
  io::Table table({{"method", 0},
                   {"task", 0},
                   {"return", 3},
                   {"std", 3},
                   {"paper (7 seeds)", 2},
                   {"paper std", 2},
                   {"env steps", 0},
                   {"wall s", 1}});
  for (const auto& r : results) {
    double pm = 0, ps = 0;
    const bool has = paper_result(r["method"], r["task"], pm, ps);
    table.add_row({r["method"].get<std::string>(), r["task"].get<std::string>(),
                   r["return_mean"].get<double>(), r["return_std"].get<double>(),
                   has ? io::Cell(pm) : io::Cell(""), has ? io::Cell(ps) : io::Cell(""),
                   r["env_steps"].get<std::int64_t>(), r["wall_seconds"].get<double>()});
  }
  std::cout << "\nAPES end to end on " << o.env << " " << task << " (" << o.preset
            << " preset, seed " << o.seed
            << "; the paper's column is its Table 2/3 over 7 seeds)\n\n";
  table.print(std::cout);
  std::printf("\nwrote %s/{bc, %s}\n", out.string().c_str(), join(methods).c_str());
  return 0;
}

void setup_run(CLI::App& app, Outcome& outcome) {
  CLI::App* cmd = app.add_subcommand("run",
                                     "Both stages end to end: one stage-1 run, then each method's "
                                     "stage 2, and a table beside the paper's.");
  auto opt = std::make_shared<RunOptions>();
  cmd->add_option("--env", opt->env, "Environment: " + join(environment_names(true)))
      ->capture_default_str();
  cmd->add_option("--task", opt->task,
                  "Transfer task. corridor: sparse-2 (default) or semi-sparse-4; stack: blocks-4 "
                  "(default)");
  cmd->add_option("--method", opt->methods, "Method (repeatable; default apes)");
  cmd->add_option("--preset", opt->preset, "Preset of both stages: quick, paper or smoke")
      ->capture_default_str();
  cmd->add_option("--seed", opt->seed, "Seed of both stages")
      ->check(whole_number())
      ->capture_default_str();
  cmd->add_option("--out", opt->out, "Output directory")->required();
  cmd->add_option("--env-set", opt->env_sets,
                  "Set one of the environment's settings for both stages: --env-set "
                  "expert_noise=0.2 (stack; repeatable; an unknown key is refused with the list)");
  cmd->add_flag("--overwrite", opt->overwrite,
                "Replace the runs in DIR (each stays until its replacement has written its first "
                "training state). Without it, finished runs of the same options are reused and "
                "interrupted ones continued");
  cmd->footer(
      "Example:\n"
      "  apes run --task sparse-2 --method apes --method rec-sac --preset quick --out runs/main\n"
      "  apes run --env stack --method apes --method apes-h1 --preset quick --out runs/stack\n"
      "Writes DIR/bc/ (stage 1) and DIR/<method>/ (stage 2) per method. Run again, it reuses the\n"
      "finished runs and continues interrupted ones (their options must be the command's).");
  cmd->callback([opt, &outcome] { run("run", outcome, [&] { return run_both(*opt); }); });
}

const Registration register_run{"run", 40, &setup_run};

}  // namespace
}  // namespace apes::cli
