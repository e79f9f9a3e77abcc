// What `apes sweep` prints on stdout: at the end, the stage-1 runs' cloning success and a table of
// the stage-2 results, mean and standard deviation over seeds of each run's 100-episode return per
// env, task, method and variant, beside the paper's number where the run is the paper's (no tag,
// no pretrained high level); with --dry-run, instead of running anything, every planned run's state
// (new, resumable, finished) and the command it would start.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include "../stages.hpp"
#include "apes/io/progress.hpp"
#include "spawn.hpp"
#include "state.hpp"

namespace apes::cli::sweep {

/// The stage-2 results as mean ± std over seeds per env, task, method and variant, beside the
/// paper's; the stage-1 runs' cloning success.
inline void print_summary(const Sweep& sweep) {
  struct Cell {
    std::vector<double> returns;
    double seconds = 0;
    std::size_t failed = 0;
    const PlannedRun* plan = nullptr;
  };
  std::vector<std::pair<std::string, Cell>> cells;
  std::vector<double> bc_success;
  for (const auto& r : sweep.runs()) {
    const auto& p = r.plan;
    if (p.stage == PlannedRun::Stage::one) {
      if (r.status == Status::done && r.result.contains("policy_success_rate"))
        bc_success.push_back(r.result["policy_success_rate"].get<double>());
      continue;
    }
    const std::string key = p.id.substr(0, p.id.rfind('/'));
    auto it =
        std::find_if(cells.begin(), cells.end(), [&](const auto& c) { return c.first == key; });
    if (it == cells.end()) {
      cells.push_back({key, {}});
      it = std::prev(cells.end());
      it->second.plan = &p;
    }
    if (r.status == Status::done && r.result.contains("return_mean")) {
      it->second.returns.push_back(r.result["return_mean"].get<double>());
      it->second.seconds += r.result.value("wall_seconds", 0.0);
    } else if (r.status == Status::failed || r.status == Status::skipped) {
      ++it->second.failed;
    }
  }
  if (!bc_success.empty()) {
    double m = 0;
    for (double v : bc_success) m += v;
    std::printf("stage 1: %zu runs, cloned policy's success %.3f (mean over seeds)\n",
                bc_success.size(), m / static_cast<double>(bc_success.size()));
  }
  if (cells.empty()) return;
  io::Table table({{"run", 0},
                   {"seeds", 0},
                   {"return", 3},
                   {"std", 3},
                   {"paper", 2},
                   {"paper std", 2},
                   {"wall s/run", 0},
                   {"failed", 0}});
  for (const auto& [key, c] : cells) {
    double mean = std::nan(""), std = std::nan("");
    if (!c.returns.empty()) {
      mean = 0;
      for (double v : c.returns) mean += v;
      mean /= static_cast<double>(c.returns.size());
      std = 0;
      for (double v : c.returns) std += (v - mean) * (v - mean);
      std = std::sqrt(std / static_cast<double>(c.returns.size()));
    }
    double pm = 0, ps = 0;
    const bool has = c.plan->tag.empty() && !c.plan->pretrained_high_level &&
                     paper_result(c.plan->method, c.plan->task, pm, ps);
    const auto n = static_cast<double>(std::max<std::size_t>(1, c.returns.size()));
    table.add_row({key, static_cast<std::int64_t>(c.returns.size()),
                   c.returns.empty() ? io::Cell("") : io::Cell(mean),
                   c.returns.empty() ? io::Cell("") : io::Cell(std),
                   has ? io::Cell(pm) : io::Cell(""), has ? io::Cell(ps) : io::Cell(""),
                   c.returns.empty() ? io::Cell("") : io::Cell(c.seconds / n),
                   static_cast<std::int64_t>(c.failed)});
  }
  std::printf(
      "\nsweep %s (%s preset): mean and std over seeds of each run's 100-episode return; "
      "the paper's over 7 seeds\n\n",
      sweep.spec().name.c_str(), sweep.spec().preset.c_str());
  table.print(std::cout);
  std::fflush(stdout);
}

/// The planned runs and what their folders hold now (--dry-run).
inline void print_plan(const Sweep& sweep) {
  for (std::size_t i = 0; i < sweep.size(); ++i) {
    const auto& p = sweep.runs()[i].plan;
    const fs::path d = sweep.dir() / p.id;
    const char* state = fs::exists(d / "result.json")               ? "finished"
                        : fs::exists(d / "state" / "manifest.json") ? "resumable"
                                                                    : "new";
    std::printf("%-10s %s\n", state, shell_line(sweep.command(i)).c_str());
  }
  std::printf("%zu runs; they run in %s\n", sweep.size(), sweep.dir().string().c_str());
}

}  // namespace apes::cli::sweep
