// What `apes sweep` says on stderr while it runs: one line per event (a run done, with its return
// and wall time; failed, with its log's last line and the log's path; skipped, with why) and a
// status line (runs done, running and left, failures, elapsed time, ETA), redrawn in place twice a
// second on a terminal and printed once a minute into a file. The ETA is the estimated time of
// every unfinished run spread over the sweep's slots, each run estimated from this sweep's
// finished runs most like it.
#pragma once

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "apes/io/progress.hpp"
#include "index.hpp"
#include "spawn.hpp"

namespace apes::cli::sweep {

class Progress {
 public:
  /// The progress of sweep `name` in DIR with `slots` runs at a time; its clock starts now.
  Progress(std::string name, fs::path dir, int slots)
      : name_(std::move(name)), dir_(std::move(dir)), slots_(slots) {
    tty_ = isatty(fileno(stderr)) != 0;
    start_ = io::steady_seconds();
  }

  /// A run that this sweep ran to its end in `seconds`: the ETA's estimates learn from it.
  void record(const PlannedRun& p, double seconds) {
    auto& e = estimates_[class_of(p)];
    e.first += seconds;
    e.second += 1;
  }

  /// Prints one line about run `r` of `runs` (above the status line on a terminal).
  void event(const std::vector<RunState>& runs, const RunState& r, const char* what) {
    char head[64];
    std::snprintf(
        head, sizeof head, "[%zu/%zu] ",
        count(runs, Status::done) + count(runs, Status::failed) + count(runs, Status::skipped),
        runs.size());
    std::string line = std::string(head) + what + "  " + r.plan.id;
    if (r.status == Status::done && !r.was_finished) {
      if (r.result.contains("return_mean")) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "  return %.3f", r.result["return_mean"].get<double>());
        line += buf;
      }
      line += "  " + io::format_duration(r.seconds);
      if (r.rank > 0) line += "  (rank " + std::to_string(r.rank) + ")";
    }
    if (!r.message.empty()) line += ": " + r.message;
    if (r.status == Status::failed)
      line += "  (log: " + (dir_ / log_name(r.plan.id)).string() + ")";
    clear();
    std::fprintf(stderr, "%s\n", line.c_str());
    if (tty_) last_status_ = 0;  // redraw the status line under it
  }

  /// The status line: runs done / running / left, failures, elapsed, ETA.
  void status(const std::vector<RunState>& runs, bool force = false) {
    const double t = io::steady_seconds();
    if (!force && t - last_status_ < (tty_ ? 0.5 : 60.0)) return;
    last_status_ = t;
    const std::size_t done = count(runs, Status::done), running = count(runs, Status::running),
                      failed = count(runs, Status::failed) + count(runs, Status::skipped);
    const std::size_t left = runs.size() - done - running - failed;
    std::string s = "sweep " + name_ + ": " + std::to_string(done) + "/" +
                    std::to_string(runs.size()) + " done, " + std::to_string(running) +
                    " running, " + std::to_string(left) + " left";
    if (failed > 0) s += ", " + std::to_string(failed) + " failed or skipped";
    s += "  elapsed " + io::format_duration(t - start_) + "  ETA " +
         io::format_duration(eta(runs, t));
    if (tty_) {
      clear();
      std::fprintf(stderr, "%s", s.c_str());
      status_open_ = true;
    } else {
      std::fprintf(stderr, "%s\n", s.c_str());
    }
    std::fflush(stderr);
  }

  /// Erases the status line (on a terminal), before other output.
  void clear() {
    if (status_open_) std::fprintf(stderr, "\r\033[K");
    status_open_ = false;
  }

 private:
  /// Seconds left: the estimated time of every unfinished run (the mean wall time of this sweep's
  /// finished runs of the same kind, env, task and method; else of the same stage and env; else of
  /// the same stage), spread over the slots. NaN until a run of each stage left has finished.
  double eta(const std::vector<RunState>& runs, double t) const {
    double work = 0;
    for (const auto& r : runs) {
      if (r.status != Status::pending && r.status != Status::running) continue;
      double e = estimate(r.plan);
      if (!std::isfinite(e)) return std::nan("");
      if (r.status == Status::running) e = std::max(0.0, e - (t - r.started));
      work += e;
    }
    return work / std::max(1, slots_);
  }
  static std::string class_of(const PlannedRun& p) {
    return p.stage == PlannedRun::Stage::one ? "1/" + p.env
                                             : "2/" + p.env + "/" + p.task + "/" + p.method;
  }
  double estimate(const PlannedRun& p) const {
    const auto mean_where = [&](auto pred) {
      double s = 0, n = 0;
      for (const auto& [k, v] : estimates_)
        if (pred(k)) s += v.first, n += v.second;
      return n > 0 ? s / n : std::nan("");
    };
    const std::string c = class_of(p);
    if (auto e = mean_where([&](const std::string& k) { return k == c; }); std::isfinite(e))
      return e;
    const std::string stage_env =
        c.substr(0, 2) + p.env + (p.stage == PlannedRun::Stage::one ? "" : "/");
    if (auto e = mean_where([&](const std::string& k) { return k.rfind(stage_env, 0) == 0; });
        std::isfinite(e))
      return e;
    return mean_where([&](const std::string& k) { return k.rfind(c.substr(0, 2), 0) == 0; });
  }

  std::string name_;
  fs::path dir_;
  int slots_;
  std::map<std::string, std::pair<double, double>> estimates_;  // class -> (seconds, runs)
  bool tty_ = false, status_open_ = false;
  double start_ = 0, last_status_ = 0;
};

}  // namespace apes::cli::sweep
