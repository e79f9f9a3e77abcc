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
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "apes/core/error.hpp"
#include "apes/io/checkpoint.hpp"
#include "apes/io/json_file.hpp"
#include "command.hpp"
#include "output.hpp"
#include "../../precompiled/state.hpp"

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

/// A fresh run's training-state folder, in the folder it writes into (output.hpp).
inline void start_fresh(const Output& output) {
  std::filesystem::create_directories(output.path() / kStateFolder);
}

/// What SIGINT or SIGTERM says once DIR has a training state (`counts`: its manifest's info).
inline std::string last_state_note(const std::filesystem::path& dir, const std::string& counts) {
  return "the last good training state is in " + (dir / kStateFolder).string() +
         (counts.empty() ? "" : " (" + counts + ")") +
         "; continue with the same command and --resume (apes run, apes sweep: the same command)";
}

/// What SIGINT or SIGTERM says before the run's first training state.
inline std::string no_state_yet(const Output& output) {
  return "no training state was written yet" + output.unchanged_note() + "; start the run again";
}

/// --resume: the saved file `name` in DIR must equal what this command would write; otherwise a
/// usage error names the first key that differs. `normalise`, when given, rewrites the saved
/// file first (check_same_config); a file it cannot read is compared as it is.
inline void check_same(const std::filesystem::path& dir, const std::string& name,
                       const nlohmann::json& command,
                       const std::function<nlohmann::json(const nlohmann::json&)>& normalise = {}) {
  const auto file = dir / name;
  nlohmann::json saved;
  try {
    saved = io::read_json(file);
  } catch (const Error& e) {
    throw UsageError(std::string("--resume: ") + e.what());
  }
  if (normalise) {
    try {
      saved = normalise(saved);
    } catch (const Error&) {  // an unknown key or a bad value: reported as a difference below
    }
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

/// check_same for DIR/config.json of config type C: the saved config is read over C's defaults,
/// so a key added to C after the run was made (absent from its file) compares as its default,
/// which is the behaviour the run had (a new key's default keeps the old behaviour).
template <class C>
void check_same_config(const std::filesystem::path& dir, const C& cfg) {
  check_same(dir, "config.json", io::to_json(cfg), [](const nlohmann::json& saved) {
    C c;
    io::from_json(saved, c);
    return io::to_json(c);
  });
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
/// Then an --overwrite run takes the old run's place (Output::commit), and `stop` says where the
/// state is. `extra` adds the command's own entries (stage 2: metrics.csv's rows).
template <class Trainer>
void write_state(Output& output, const io::CheckpointKind& kind, Trainer& trainer,
                 nlohmann::json info, StopMessage& stop,
                 const std::function<void(io::CheckpointWriter&)>& extra = {}) {
  io::CheckpointWriter w(output.path() / kStateFolder, kind);
  trainer.save_state(w);
  if (extra) extra(w);
  const std::string counts = info.dump();
  info["threads"] = thread_count();
  w.commit(info);
  output.commit();
  stop.set(last_state_note(output.path(), counts));
}

/// After training: a run without training states (checkpoint_every = 0) takes its place now, and
/// an interrupt from here on says what it can.
inline void training_done(Output& output, StopMessage& stop) {
  if (!output.replacing()) return;
  output.commit();
  if (!std::filesystem::exists(output.path() / kStateFolder / io::kManifestFile))
    stop.set("no training state was written (checkpoint_every is 0); start the run again");
}

/// The message of a numerical fault with where the last good training state is.
inline Error fault_with_state(const Error& e, const Output& output) {
  const auto state = output.path() / kStateFolder;
  std::string where = "no training state was written before it" + output.unchanged_note();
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
