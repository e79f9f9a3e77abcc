// Where every run of a sweep stands, and the file that says so. A run is pending, running, done,
// failed, or skipped (its stage-1 run failed or was skipped); RunState adds what this sweep saw of
// it: its exit code, rank, wall time, result, or why it failed. DIR/sweep-<name>.json, the index,
// holds the spec and every run's state; the sweep rewrites it atomically after every change, so
// that whoever reads it while the sweep runs reads a whole file.
#pragma once

#include <algorithm>
#include <cstddef>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "../output.hpp"
#include "apes/io/json_file.hpp"
#include "apes/io/sweep_spec.hpp"
#include "spawn.hpp"

namespace apes::cli::sweep {

using io::PlannedRun;

enum class Status { pending, running, done, failed, skipped };

inline const char* status_name(Status s) {
  switch (s) {
    case Status::pending:
      return "pending";
    case Status::running:
      return "running";
    case Status::done:
      return "done";
    case Status::failed:
      return "failed";
    case Status::skipped:
      return "skipped";
  }
  return "?";
}

struct RunState {
  PlannedRun plan;
  Status status = Status::pending;
  bool was_finished = false;  // result.json existed before this sweep started it
  int exit_code = 0;
  int rank = 0;
  double started = 0;   // io::steady_seconds() at launch
  double seconds = 0;   // wall time of this sweep's attempt
  std::string message;  // a failure's last log line, or why it was skipped
  nlohmann::json result;
};

/// How many runs have status `s`.
inline std::size_t count(const std::vector<RunState>& runs, Status s) {
  return static_cast<std::size_t>(
      std::count_if(runs.begin(), runs.end(), [&](const auto& r) { return r.status == s; }));
}

/// DIR/sweep-<name>.json.
inline fs::path index_path(const fs::path& dir, const std::string& name) {
  return dir / ("sweep-" + name + ".json");
}

/// Writes the index of `runs` (atomically).
inline void write_index(const fs::path& dir, const io::SweepSpec& spec,
                        const std::vector<RunState>& runs_state) {
  nlohmann::json runs = nlohmann::json::array();
  for (const auto& r : runs_state) {
    const auto& p = r.plan;
    nlohmann::json j{{"id", p.id},
                     {"stage", p.stage == PlannedRun::Stage::one ? 1 : 2},
                     {"env", p.env},
                     {"seed", p.seed},
                     {"status", status_name(r.status)},
                     {"log", log_name(p.id)}};
    if (p.stage == PlannedRun::Stage::one && !p.tag.empty()) j["stage1_tag"] = p.tag;
    if (p.stage == PlannedRun::Stage::two) {
      j["task"] = p.task;
      j["method"] = p.method;
      j["tag"] = p.tag;
      j["pretrained_high_level"] = p.pretrained_high_level;
      j["from"] = p.from;
    }
    if (r.status == Status::done || r.status == Status::failed) {
      j["exit_code"] = r.exit_code;
      j["sweep_seconds"] = r.seconds;
      j["finished_earlier"] = r.was_finished;
      if (r.rank > 0) j["rank"] = r.rank;
    }
    if (!r.message.empty()) j["message"] = r.message;
    if (r.status == Status::done) j["result"] = r.result;
    runs.push_back(std::move(j));
  }
  const auto n = [&](Status s) { return count(runs_state, s); };
  nlohmann::json index{{"name", spec.name},
                       {"spec", io::to_json(spec)},
                       {"updated", timestamp()},
                       {"counts",
                        {{"runs", runs_state.size()},
                         {"done", n(Status::done)},
                         {"running", n(Status::running)},
                         {"pending", n(Status::pending)},
                         {"failed", n(Status::failed)},
                         {"skipped", n(Status::skipped)}}},
                       {"runs", runs}};
  io::write_json(index_path(dir, spec.name), index);
}

}  // namespace apes::cli::sweep
