// A sweep under way: its runs and what happens to them, shared by the local scheduler and, under
// MPI, by rank 0, which alone keeps it. A run becomes ready when the stage-1 run it reuses is done
// (and is skipped when that run failed or was skipped); it starts with --resume when its folder
// holds a training state or a result, with --overwrite when the folder holds a run that stopped
// before its first state; its end is done (result.json is there and readable) or failed. Every
// change is reported (progress.hpp) and written to the index (index.hpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "../output.hpp"
#include "apes/core/file.hpp"
#include "apes/io/json_file.hpp"
#include "apes/io/sweep_spec.hpp"
#include "index.hpp"
#include "plan.hpp"
#include "progress.hpp"
#include "spawn.hpp"

namespace apes::cli::sweep {

class Sweep {
 public:
  /// The runs of `plan` in DIR, `slots` at a time (for the ETA); a run whose folder holds
  /// result.json was finished earlier.
  Sweep(io::SweepSpec spec, std::vector<PlannedRun> plan, fs::path dir, int slots)
      : spec_(std::move(spec)),
        dir_(std::move(dir)),
        exe_(self_path()),
        progress_(spec_.name, dir_, slots) {
    for (auto& p : plan) {
      RunState r;
      r.plan = std::move(p);
      runs_.push_back(std::move(r));
    }
    for (auto& r : runs_) r.was_finished = fs::exists(dir_ / r.plan.id / "result.json");
  }

  const std::vector<RunState>& runs() const { return runs_; }
  std::size_t size() const { return runs_.size(); }
  const io::SweepSpec& spec() const { return spec_; }
  const fs::path& dir() const { return dir_; }
  const std::string& exe() const { return exe_; }
  std::size_t count(Status s) const { return sweep::count(runs_, s); }

  /// The next run that may start now (its stage-1 run done), or none.
  std::optional<std::size_t> next_ready() {
    for (std::size_t i = 0; i < runs_.size(); ++i) {
      auto& r = runs_[i];
      if (r.status != Status::pending) continue;
      if (r.plan.from.empty()) return i;
      const auto& dep = runs_[index_of(r.plan.from)];
      if (dep.status == Status::done) return i;
      if (dep.status == Status::failed || dep.status == Status::skipped) {
        r.status = Status::skipped;
        r.message = "its stage-1 run " + r.plan.from + " " + status_name(dep.status);
        progress_.event(runs_, r, "skipped");
        write_index();
      }
    }
    return std::nullopt;
  }
  bool any_pending() const { return count(Status::pending) > 0; }

  /// The command of run i as it should start now: with --resume when it has a state or a
  /// result, with --overwrite when its folder holds a run that stopped before its first state.
  std::vector<std::string> command(std::size_t i) const {
    const auto& p = runs_[i].plan;
    const FolderContents c = inspect_folder(dir_ / p.id);
    const bool run = c.what == FolderContents::What::run;
    return command_of(spec_, p, run && (c.finished || c.has_state),
                      run && !c.finished && !c.has_state);
  }

  void started(std::size_t i, int rank) {
    auto& r = runs_[i];
    r.status = Status::running;
    r.rank = rank;
    r.started = io::steady_seconds();
    write_index();
  }

  /// A run ended with `code`; `result_text` is its result.json as the runner read it (a worker's
  /// copy under MPI; empty: read it here).
  void finished(std::size_t i, int code, double seconds, const std::string& result_text = "") {
    auto& r = runs_[i];
    r.exit_code = code;
    r.seconds = seconds;
    const fs::path result = dir_ / r.plan.id / "result.json";
    if (code == 0 && !result_text.empty() && !fs::exists(result)) {
      fs::create_directories(result.parent_path());
      write_file_atomically(
          result,
          std::span(reinterpret_cast<const std::uint8_t*>(result_text.data()), result_text.size()));
    }
    if (code == 0 && fs::exists(result)) {
      r.status = Status::done;
      try {
        r.result = io::read_json(result);
        r.result.erase("curve");
      } catch (const Error& e) {
        r.status = Status::failed;
        r.message = e.what();
      }
    } else {
      r.status = Status::failed;
      r.message =
          code == 0 ? "exited 0 without result.json" : failure_message(dir_ / log_name(r.plan.id));
    }
    if (r.status == Status::done && !r.was_finished) progress_.record(r.plan, seconds);
    progress_.event(
        runs_, r,
        r.status == Status::done ? (r.was_finished ? "finished earlier" : "done") : "FAILED");
    write_index();
  }

  /// A run that this sweep stopped (interrupted) goes back to pending.
  void stopped(std::size_t i) {
    runs_[i].status = Status::pending;
    write_index();
  }

  /// The status line (progress.hpp), at most twice a second on a terminal (once a minute
  /// elsewhere) unless forced, and its erasure.
  void status(bool force = false) { progress_.status(runs_, force); }
  void clear_status() { progress_.clear(); }

  /// DIR/sweep-<name>.json (index.hpp).
  void write_index() const { sweep::write_index(dir_, spec_, runs_); }

 private:
  std::size_t index_of(const std::string& id) const {
    for (std::size_t i = 0; i < runs_.size(); ++i)
      if (runs_[i].plan.id == id) return i;
    throw Error("no run " + id, "apes sweep");
  }

  io::SweepSpec spec_;
  fs::path dir_;
  std::string exe_;
  Progress progress_;
  std::vector<RunState> runs_;
};

}  // namespace apes::cli::sweep
