// `apes sweep`'s main loop, without MPI and on rank 0 under MPI: it keeps `--jobs` runs going as
// child processes of its own and, under MPI, one on every worker rank (mpi.hpp), starting each run
// once it is ready (state.hpp) and reaping each as it ends, every 50 ms. SIGINT or SIGTERM only
// sets a flag here: the loop then sends SIGTERM to its children (a run ends at once and keeps its
// last training state), puts their runs back to pending, ends the worker ranks, and returns 130;
// the same command started again resumes.
#pragma once

#include <signal.h>
#include <sys/types.h>

#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

#include "../output.hpp"
#include "apes/io/progress.hpp"
#include "mpi.hpp"
#include "spawn.hpp"
#include "state.hpp"

namespace apes::cli::sweep {

inline volatile sig_atomic_t g_stop = 0;
inline void on_stop(int) { g_stop = 1; }

/// From now on SIGINT and SIGTERM ask the scheduler to stop.
inline void catch_stop_signals() { on_stop_signals(on_stop); }

/// Runs the sweep: `local_slots` runs at a time in this process and, under MPI, one on each of
/// the `ranks - 1` worker ranks. Returns 130 when interrupted, else 0.
inline int schedule(Sweep& sweep, int local_slots, int ranks) {
  struct Local {
    pid_t pid = -1;
    std::size_t index = 0;
    double t0 = 0;
  };
  std::vector<Local> local;
  Workers workers(ranks);
  bool interrupted = false;
  sweep.write_index();
  for (;;) {
    for (auto it = local.begin(); it != local.end();) {
      const auto code = ended(it->pid);
      if (!code) {
        ++it;
        continue;
      }
      if (interrupted && *code != 0)
        sweep.stopped(it->index);
      else
        sweep.finished(it->index, *code, io::steady_seconds() - it->t0);
      it = local.erase(it);
    }
    workers.collect(sweep);  // workers that report a run and ask for the next
    if (g_stop && !interrupted) {
      interrupted = true;
      sweep.clear_status();
      std::fprintf(stderr,
                   "apes sweep: interrupted: ending the running runs (their training state "
                   "stays); run the same command again to resume\n");
      for (const auto& l : local) kill(l.pid, SIGTERM);
      workers.abort(sweep);  // the workers' runs die with them
    }
    if (!interrupted) {
      while (static_cast<int>(local.size()) < local_slots) {
        const auto i = sweep.next_ready();
        if (!i) break;
        const auto args = sweep.command(*i);
        sweep.started(*i, 0);
        local.push_back({spawn(sweep.exe(), args, sweep.dir(), log_name(sweep.runs()[*i].plan.id)),
                         *i, io::steady_seconds()});
      }
      workers.assign(sweep);
    }
    // Nothing runs and nothing more will start (a pending run waits only for a stage-1 run,
    // which is pending or running itself, so this means every run is settled).
    const bool busy = !local.empty() || workers.busy();
    const bool over = !busy && (interrupted || !sweep.any_pending());
    if (over && workers.stop_waiting()) break;
    sweep.status();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  sweep.status(true);
  sweep.clear_status();
  std::fprintf(stderr, "\n");
  return interrupted ? 130 : 0;
}

}  // namespace apes::cli::sweep
