// `apes sweep`: every run of a sweep spec (io/sweep_spec.hpp), N at a time, resumable.
//
//   apes sweep SPEC.json --out DIR [--jobs N] [--dry-run]
//   mpirun -n K apes sweep SPEC.json --out DIR          (built with -DAPES_WITH_MPI=ON)
//
// Each run is a child process of this executable (`apes bc ...` or `apes transfer ...`) started in
// DIR with the run's folder as --out, its output appended to DIR/logs/<run>.log. Processes, not
// threads: a run that crashes or stops on a numerical fault takes nothing else down, each run has
// its own OpenMP thread count, and a run's result is bit-identical to the same command typed by
// hand, whichever rank or slot ran it. A stage-2 run that reuses stage-1 modules starts once its
// stage-1 run has finished; stage-1 runs are started first.
//
// Started again, a sweep skips finished runs (their folders hold result.json; the child checks
// that their config is the spec's) and resumes unfinished ones from their training state
// (`--resume`); killed, it loses at most what its runs did since their last training-state
// checkpoint (children die with the sweep). DIR/sweep-<name>.json, rewritten atomically after
// every change, lists every run with its status, time and result.
//
// Under mpirun, rank 0 hands out runs dynamically (a rank that finishes gets the next ready run)
// and gathers every result: a worker sends its run's result.json, which rank 0 writes into its
// DIR when the file is not there (DIR on a shared file system needs nothing gathered). Rank 0
// also runs --jobs runs itself (default 1 under MPI); every other rank runs one at a time.
//
// The parts, in sweep/: plan.hpp (the catalog, the check of every run's config before anything
// runs, each run's command line), spawn.hpp (child processes and their logs), index.hpp (every
// run's status and DIR/sweep-<name>.json), progress.hpp (the lines on stderr and the ETA),
// state.hpp (the sweep's runs and what happens to them), scheduler.hpp (the main loop and its
// signals), mpi.hpp (rank 0 and the worker ranks), summary.hpp (the table at the end, --dry-run's
// list). This file holds the command line and the order of the steps.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "apes/io/json_file.hpp"
#include "apes/io/sweep_spec.hpp"
#include "command.hpp"
#include "output.hpp"
#include "sweep/index.hpp"
#include "sweep/mpi.hpp"
#include "sweep/plan.hpp"
#include "sweep/scheduler.hpp"
#include "sweep/spawn.hpp"
#include "sweep/state.hpp"
#include "sweep/summary.hpp"

namespace apes::cli {
namespace {

struct SweepOptions {
  std::string spec;
  std::string out;
  std::string preset;  // overrides the spec's
  int jobs = 0;        // 0: the default (see setup_sweep)
  bool dry_run = false;
};

int run_sweep(const SweepOptions& o) {
  namespace fs = std::filesystem;
  using sweep::Status;
  if (o.out.empty()) throw UsageError("--out DIR is required");
  io::SweepSpec spec = io::load_sweep_spec(o.spec);
  if (!o.preset.empty()) {
    if (o.preset != "paper" && o.preset != "quick" && o.preset != "smoke")
      throw UsageError("--preset: unknown preset '" + o.preset +
                       "'; valid presets: paper, quick, smoke");
    spec.preset = o.preset;
  }
  const io::SweepCatalog known = sweep::catalog();
  std::vector<io::PlannedRun> plan = io::expand(spec, known, o.spec);
  sweep::check_overrides(spec, plan, known, o.spec);

  const sweep::Mpi mpi{};  // MPI only under mpirun (sweep/mpi.hpp); finalised on return
  const int ranks = mpi.ranks();
  const fs::path dir = fs::absolute(o.out);
  if (mpi.rank() > 0) return sweep::run_worker(mpi.rank(), dir, sweep::self_path());
  int slots = o.jobs;
  if (slots <= 0)
    slots = ranks > 1
                ? 1
                : std::max(1, static_cast<int>(std::thread::hardware_concurrency()) / spec.threads);
  sweep::Sweep state(spec, std::move(plan), dir, slots + (ranks - 1));
  if (o.dry_run) {
    sweep::print_plan(state);
    return 0;
  }
  fs::create_directories(dir);
  // DIR/.sweep.lock for the process's lifetime: two sweeps never run in one folder.
  const FolderLock lock(dir, ".sweep.lock", std::to_string(getpid()),
                        "another sweep is running in this folder");
  io::write_json(dir / ("spec-" + spec.name + ".json"), io::to_json(spec));
  std::fprintf(
      stderr, "apes sweep %s: %zu runs (%zu finished earlier) into %s, %d at a time%s\n",
      spec.name.c_str(), state.size(),
      static_cast<std::size_t>(std::count_if(state.runs().begin(), state.runs().end(),
                                             [](const auto& r) { return r.was_finished; })),
      dir.string().c_str(), slots + (ranks - 1),
      ranks > 1 ? (" on " + std::to_string(ranks) + " MPI ranks").c_str() : "");
  sweep::catch_stop_signals();
  const int code = sweep::schedule(state, slots, ranks);
  sweep::print_summary(state);
  std::printf("\nindex: %s\n", sweep::index_path(dir, spec.name).string().c_str());
  if (code != 0) return code;
  const std::size_t bad = state.count(Status::failed) + state.count(Status::skipped);
  if (bad > 0) {
    std::fprintf(stderr,
                 "apes sweep: %zu run(s) failed or were skipped (their logs are in %s/logs); fix "
                 "the cause and run the same command again\n",
                 bad, dir.string().c_str());
    return kFailure;
  }
  return 0;
}

void setup_sweep(CLI::App& app, Outcome& outcome) {
  CLI::App* cmd = app.add_subcommand(
      "sweep",
      "Every run of a sweep spec (sweeps/*.json), N at a time or over MPI ranks; "
      "resumable.");
  auto opt = std::make_shared<SweepOptions>();
  cmd->add_option("spec", opt->spec, "The sweep spec (JSON, strict keys)")->required();
  cmd->add_option("--out", opt->out, "Output directory of every run")->required();
  cmd->add_option("--jobs", opt->jobs,
                  "Runs at once in this process (default: cores / the spec's threads; 1 under "
                  "mpirun, where every other rank runs one)")
      ->check(CLI::Range(1, 1024));
  cmd->add_option("--preset", opt->preset,
                  "Preset of every run instead of the spec's (quick, paper or smoke; use another "
                  "--out per preset)");
  cmd->add_flag("--dry-run", opt->dry_run, "List the runs, their state and commands; run nothing");
  cmd->footer(
      "Examples:\n"
      "  apes sweep sweeps/table2-corridor.json --out runs/table2 --jobs 2\n"
      "  apes sweep sweeps/table2-stack.json --out runs/table2 --jobs 2\n"
      "  mpirun -n 8 apes sweep sweeps/table2-corridor.json --out /shared/runs/table2\n"
      "Run folders: DIR/bc/<env>/seed-S (stage 1, shared by every method that reuses it) and\n"
      "DIR/<env>/<task>/<method>[@tag][+pretrained]/seed-S; logs in DIR/logs/; the index with "
      "every\n"
      "run's status and result in DIR/sweep-<name>.json. Interrupted, the same command resumes.\n"
      "Exit codes: 0 every run done, 1 a run failed, 2 a bad spec, 130 interrupted.");
  cmd->callback([opt, &outcome] { run("sweep", outcome, [&] { return run_sweep(*opt); }); });
}

const Registration register_sweep{"sweep", 45, &setup_sweep};

}  // namespace
}  // namespace apes::cli
