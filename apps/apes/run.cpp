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
};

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
  if (std::filesystem::exists(bc / "result.json") &&
      std::filesystem::exists(bc / "checkpoint" / "pi_l.params")) {
    std::fprintf(stderr, "stage 1: reusing the finished run in %s\n", bc.string().c_str());
  } else {
    BcOptions b;
    b.env = o.env;
    b.preset = o.preset;
    b.seed = o.seed;
    b.seed_given = true;
    b.out = bc.string();
    if (const int code = run_bc(b); code != 0) return code;
  }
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
    t.quiet_table = true;
    results.push_back(run_transfer(t));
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
  cmd->add_option("--env", opt->env, "Environment: corridor or stack")->capture_default_str();
  cmd->add_option("--task", opt->task,
                  "Transfer task. corridor: sparse-2 (default) or semi-sparse-4; stack: blocks-4 "
                  "(default)");
  cmd->add_option("--method", opt->methods, "Method (repeatable; default apes)");
  cmd->add_option("--preset", opt->preset, "Preset of both stages: quick, paper or smoke")
      ->capture_default_str();
  cmd->add_option("--seed", opt->seed, "Seed of both stages")->capture_default_str();
  cmd->add_option("--out", opt->out, "Output directory")->required();
  cmd->footer(
      "Example:\n"
      "  apes run --task sparse-2 --method apes --method rec-sac --preset quick --out runs/main\n"
      "  apes run --env stack --method apes --method apes-h1 --preset quick --out runs/stack\n"
      "Writes DIR/bc/ (stage 1, reused when finished) and DIR/<method>/ (stage 2) per method.");
  cmd->callback([opt, &outcome] { run("run", outcome, [&] { return run_both(*opt); }); });
}

const Registration register_run{"run", 40, &setup_run};

}  // namespace
}  // namespace apes::cli
