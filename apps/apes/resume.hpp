// Training-state checkpoints and --resume, shared by `apes bc` and `apes transfer`.
//
// A run directory DIR holds, besides its outputs, DIR/state/: the latest training-state
// checkpoint (io::CheckpointWriter's manifest and generation files), written every
// checkpoint_every updates (stage 1) or env steps (stage 2) at an episode boundary and once more
// after the last episode. `--resume` rebuilds the trainer from the command's options, checks that
// they are the run's (DIR/config.json, DIR/run.json) and that the thread count is the same, loads
// the state and continues: the run ends bit-identical to one that was never interrupted.
// A finished run (DIR/result.json exists) is left as it is.
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "apes/core/error.hpp"
#include "apes/io/checkpoint.hpp"
#include "apes/io/json_file.hpp"
#include "command.hpp"
#include "../trainers/state.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace apes::cli {

inline constexpr const char* kStateFolder = "state";

/// The OpenMP threads of this process (the matrix products' partition depends on it).
inline int thread_count() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}

/// A fresh run: creates DIR and DIR/state/ and removes a previous run's state and result, so that
/// a later --resume never continues or reports someone else's run.
inline void start_fresh(const std::filesystem::path& dir) {
  const auto run = io::RunDirectory::create(dir);
  std::filesystem::remove(run.file("result.json"));
  std::filesystem::remove_all(run.file(kStateFolder));
  std::filesystem::create_directories(run.file(kStateFolder));
}

/// --resume: the saved file `name` in DIR must equal what this command would write; otherwise a
/// usage error names the first key that differs.
inline void check_same(const std::filesystem::path& dir, const std::string& name,
                       const nlohmann::json& command) {
  const auto file = dir / name;
  nlohmann::json saved;
  try {
    saved = io::read_json(file);
  } catch (const Error& e) {
    throw UsageError(std::string("--resume: ") + e.what());
  }
  if (saved == command) return;
  std::string key;
  for (const auto& [k, v] : command.items())
    if (key.empty() && (!saved.contains(k) || saved[k] != v)) key = k;
  if (saved.is_object())
    for (const auto& [k, v] : saved.items())
      if (key.empty() && !command.contains(k)) key = k;
  auto value = [&](const nlohmann::json& j) {
    return j.is_object() && j.contains(key) ? j[key].dump() : std::string("(absent)");
  };
  throw UsageError("--resume: " + file.string() + " differs from this command's at key '" + key +
                   "' (the run has " + value(saved) + ", the command " + value(command) +
                   "); resume with the run's original options");
}

/// --resume of a run directory: true when the run is finished (says so on stderr: nothing to
/// do). Call after check_same.
inline bool finished(const std::filesystem::path& dir, const char* command) {
  if (!std::filesystem::exists(dir / "result.json")) return false;
  std::fprintf(stderr,
               "apes %s: the run in %s is finished (result.json exists); nothing to resume\n",
               command, dir.string().c_str());
  return true;
}

/// --resume: the run's latest training state. A usage error when DIR has none (or a damaged one)
/// or when it was written with another thread count.
inline io::Checkpoint open_state(const std::filesystem::path& dir, const io::CheckpointKind& kind) {
  if (!std::filesystem::exists(dir / kStateFolder / io::kManifestFile))
    throw UsageError("--resume: " + dir.string() +
                     " holds no training-state checkpoint (state/manifest.json): the run stopped "
                     "before its first one, or it is not a run directory; start it again without "
                     "--resume");
  try {
    io::Checkpoint ck = io::Checkpoint::open(dir / kStateFolder, kind);
    const auto threads = ck.info().at("threads").get<int>();
    if (threads != thread_count())
      throw UsageError("--resume: the run used " + std::to_string(threads) +
                       " thread(s) and this command " + std::to_string(thread_count()) +
                       "; resume with --threads " + std::to_string(threads) +
                       " to continue bit-identically");
    return ck;
  } catch (const Error& e) {
    throw UsageError(std::string("--resume: cannot use the training state: ") + e.what());
  } catch (const nlohmann::json::exception& e) {
    throw UsageError(std::string("--resume: the training state's manifest is malformed: ") +
                     e.what());
  }
}

/// Writes the trainer's state as the newest checkpoint in DIR/state/ (the previous one stays
/// valid until this one's manifest is in place). `info` goes into the manifest.
template <class Trainer>
void write_state(const std::filesystem::path& dir, const io::CheckpointKind& kind, Trainer& trainer,
                 nlohmann::json info) {
  io::CheckpointWriter w(dir / kStateFolder, kind);
  trainer.save_state(w);
  info["threads"] = thread_count();
  w.commit(info);
}

/// The message of a numerical fault with where the last good training state is.
inline Error fault_with_state(const Error& e, const std::filesystem::path& dir) {
  const auto state = dir / kStateFolder;
  std::string where = "no training state was written before it";
  if (std::filesystem::exists(state / io::kManifestFile)) {
    where = "the last good training state is in " + state.string();
    try {
      const auto m = io::read_json(state / io::kManifestFile);
      where += " (" + m.at("info").dump() + ")";
    } catch (const std::exception&) {
    }
  }
  return Error(e.problem() + "; " + where, e.place());
}

}  // namespace apes::cli
