// Trained runs read back from their folders: the modules of a stage-1 run, and the policy of a
// stage-2 run, acting in a user's own loop or evaluated again.
//
//   auto run = apes::methods::Stage2Run::read("runs/apes/seed-0", "corridor");
//   auto pi = apes::methods::load_policy<apes::CorridorMaze<>, apes::paper::kCorridorDepth>(run);
//   apes::data::Episode<apes::CorridorMaze<>> ep;
//   apes::Rng rng(0);
//   auto env = pi->begin_episode(ep, rng);     // the run's task, reset
//   const auto a = pi->action(ep, true, rng);  // argmax z and the mean action
//   pi->final_evaluation().mean();             // the run's result.json return_mean again
//
// A run folder is what `apes bc` / `apes transfer` (or a sweep) writes: config.json, run.json
// (stage 2: method, env, task, from, from_checkpoint) and checkpoint/. A stage-2 run that reuses
// stage-1 modules (a prior or pi^L) reads them from the stage-1 run run.json names (a sweep's
// relative name found above the run, wherever the sweep's folder now is), or from where it has
// moved; its fingerprint must be the one the run recorded. Every problem throws
// apes::Error naming the file or folder.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "apes/algo/stage1_config.hpp"
#include "apes/algo/stage2_config.hpp"
#include "apes/algo/stage2_types.hpp"
#include "apes/core/error.hpp"
#include "apes/core/file.hpp"
#include "apes/core/hash.hpp"
#include "apes/core/rng.hpp"
#include "apes/data/episode.hpp"
#include "apes/env/rollout.hpp"
#include "apes/io/checkpoint.hpp"
#include "apes/io/config.hpp"
#include "apes/io/json_file.hpp"
#include "apes/methods/priors.hpp"
#include "apes/methods/registry.hpp"

namespace apes::methods {

/// A stage-1 run's folder that is not there: a caller that knows where its user keeps the run
/// (a stage-2 run's record of it, a command-line option) catches it to say how to give it.
struct MissingStage1Run : Error {
  explicit MissingStage1Run(const std::filesystem::path& dir)
      : Error(dir.string() + ": no such stage-1 run directory", ""), dir(dir) {}
  std::filesystem::path dir;
};

/// The modules of the finished stage-1 run in `dir`: its checkpoint and the sizes its config.json
/// gives. The run must have been made on environment `env` (its result.json says). Throws
/// MissingStage1Run when `dir` is not there, Error when it is not a finished run of `env`.
inline Stage1Modules stage1_modules(const std::filesystem::path& dir, std::string_view env) {
  if (!std::filesystem::is_directory(dir)) throw MissingStage1Run(dir);
  for (const char* f : {"config.json", "result.json", "checkpoint/pi_l.params"})
    if (!std::filesystem::exists(dir / f))
      throw Error(dir.string() + " is not a finished stage-1 run: " + f +
                  " is missing (run apes bc first)");
  Stage1Config c;
  io::load_config(dir / "config.json", c);
  const nlohmann::json r = io::read_json(dir / "result.json");
  if (!r.contains("env") || r["env"] != env)
    throw Error("the stage-1 run was made on environment " +
                    (r.contains("env") ? r["env"].dump() : std::string("(unknown)")) + ", not " +
                    std::string(env),
                (dir / "result.json").string());
  return Stage1Modules::of(c, dir / "checkpoint");
}

/// The fingerprint of a stage-1 run's modules: FNV-1a over the names and bytes of every file in
/// DIR/checkpoint/, in name order. A stage-2 run records it (run.json's from_checkpoint), so that
/// nothing continues, or acts, with modules other than those it was trained with (the stage-1 run
/// made again, on another CPU or by another version).
inline std::string stage1_fingerprint(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir / "checkpoint"))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::uint64_t h = kFnv1a64Offset;
  for (const auto& f : files) {
    const std::string name = f.filename().string();
    h = fnv1a64({reinterpret_cast<const std::uint8_t*>(name.data()), name.size() + 1}, h);
    h = fnv1a64(read_file_bytes(f), h);
  }
  char text[32];
  std::snprintf(text, sizeof text, "fnv1a64:%016llx", static_cast<unsigned long long>(h));
  return text;
}

/// A stage-2 run's folder as its files describe it.
template <class Methods = All>
struct Stage2RunOf {
  std::filesystem::path dir;
  nlohmann::json info;  ///< run.json
  Stage2Config config;  ///< config.json
  std::string method;
  /// The stage-1 run its modules come from (empty when it reuses none).
  std::filesystem::path from;
  /// Whether the method (or pretrained_high_level) reuses stage-1 modules.
  bool needs_stage1 = false;

  /// Reads DIR/run.json and DIR/config.json of a stage-2 run on environment `env`; `from`, when
  /// given, is where its stage-1 run is now (instead of run.json's "from").
  static Stage2RunOf read(const std::filesystem::path& dir, std::string_view env,
                          const std::filesystem::path& from = {}) {
    Stage2RunOf r;
    r.dir = dir;
    for (const char* f : {"run.json", "config.json"})
      if (!std::filesystem::exists(dir / f))
        throw Error(dir.string() + " is not a stage-2 run: " + f + " is missing");
    r.info = io::read_json(dir / "run.json");
    if (!r.info.is_object() || !r.info.contains("method"))
      throw Error("not a stage-2 run's run.json (no method)", (dir / "run.json").string());
    io::load_config(dir / "config.json", r.config);
    if (r.info.value("env", "") != env)
      throw Error("the run was made on environment " + r.info.value("env", std::string("?")) +
                      ", not " + std::string(env),
                  (dir / "run.json").string());
    r.method = r.info.at("method").get<std::string>();
    with_method(Methods{}, r.method, [&](auto tag) {
      r.needs_stage1 =
          needs_stage1_v<typename decltype(tag)::type> || r.config.pretrained_high_level;
    });
    if (r.needs_stage1)
      r.from = from.empty() ? recorded_from(dir, r.info.value("from", std::string())) : from;
    return r;
  }

  /// run.json's "from" as a folder: as written when it holds a checkpoint from here; a relative
  /// one (a sweep's: relative to the sweep's folder, where its runs ran) found under the nearest
  /// folder above the run that holds it; else as written (the trainer then says it is not there).
  static std::filesystem::path recorded_from(const std::filesystem::path& dir,
                                             const std::filesystem::path& from) {
    namespace fs = std::filesystem;
    if (from.empty() || from.is_absolute() || fs::is_directory(from / "checkpoint")) return from;
    std::error_code ec;
    fs::path up = fs::absolute(dir, ec);
    for (; !ec && !up.empty(); up = up.parent_path()) {
      if (fs::is_directory(up / from / "checkpoint")) return up / from;
      if (up == up.parent_path()) break;
    }
    return from;
  }

  /// How a user gives where a moved stage-1 run is now, by default.
  static constexpr std::string_view kWhereNow = "give where it is now (run.json's from)";

  /// Calls f(std::type_identity<Stage2 trainer type>{}, modules) for the run's method on E with
  /// pi^H's history depth D; `modules` is the stage-1 run's (checked against run.json's
  /// fingerprint) or null. The trainer f builds from them is the run's: T(config,
  /// E::transfer_task(config.task), modules, environment), ready for load_checkpoint() (its
  /// final modules) or load_state() (its last training state). `where_now` ends the message for a
  /// stage-1 run that is not where the run says: how the caller's user gives where it is now.
  template <class E, std::size_t D, class F>
  void with_trainer(std::string_view env, F&& f, std::string_view where_now = kWhereNow) const {
    with_method(Methods{}, method, [&](auto tag) {
      using M = typename decltype(tag)::type;
      if (!needs_stage1) {
        f(std::type_identity<Transfer<E, M, D>>{}, static_cast<const Stage1Modules*>(nullptr));
        return;
      }
      const Stage1Modules modules = [&] {
        try {
          return stage1_modules(from, env);
        } catch (const MissingStage1Run&) {
          throw Error("the run's stage-1 run " + from.string() + " is not there; " +
                      std::string(where_now));
        }
      }();
      if (stage1_fingerprint(from) != info.value("from_checkpoint", std::string()))
        throw Error("the stage-1 checkpoint in " + from.string() +
                    " is not the one the run was trained from (run.json's from_checkpoint)");
      f(std::type_identity<Transfer<E, M, D>>{}, &modules);
    });
  }
};
using Stage2Run = Stage2RunOf<>;

/// A trained stage-2 policy, whatever its method: it acts as its trainer acted (Stage2::action)
/// and evaluates as it evaluated. One thread at a time per policy (it owns the workspaces).
template <class E>
class TrainedPolicy {
 public:
  virtual ~TrainedPolicy() = default;
  TrainedPolicy(const TrainedPolicy&) = delete;
  TrainedPolicy& operator=(const TrainedPolicy&) = delete;

  const Stage2Run& run() const { return run_; }
  const Stage2Config& config() const { return run_.config; }
  const std::string& method() const { return run_.method; }
  /// The env steps of training behind the modules loaded: result.json's for the final modules,
  /// the training state's own for a state.
  virtual std::int64_t env_steps() const = 0;

  /// A fresh copy of the run's environment on its task, reset with `rng`; `ep` holds its first
  /// observation. Append each action and the observation after it to `ep`.
  virtual E begin_episode(data::Episode<E>& ep, Rng& rng) const = 0;
  /// The action at the last step of `ep`: a sample, or argmax z and the mean action.
  virtual typename E::Action action(const data::Episode<E>& ep, bool deterministic, Rng& rng) = 0;
  /// `episodes` evaluation episodes from `rng` (the run's eval_deterministic).
  virtual ReturnStats evaluate(std::int64_t episodes, Rng rng) = 0;
  /// The run's final evaluation again (result.json's return_mean, return_std, success_rate).
  virtual ReturnStats final_evaluation(std::optional<std::int64_t> episodes = std::nullopt) = 0;

 protected:
  explicit TrainedPolicy(Stage2Run run) : run_(std::move(run)) {}

 private:
  Stage2Run run_;
};

namespace trained_detail {
template <class E, class T>
class PolicyOf final : public TrainedPolicy<E> {
 public:
  /// The run's final modules (checkpoint/), or its training state `state` when given.
  PolicyOf(const Stage2Run& run, const Stage1Modules* modules, const E& environment,
           const io::Checkpoint* state)
      : TrainedPolicy<E>(run),
        trainer_(run.config, E::transfer_task(run.config.task), modules, environment) {
    if (state) {
      trainer_.load_state(*state);
      env_steps_ = trainer_.env_steps();
    } else {
      trainer_.load_checkpoint(run.dir / "checkpoint");
      env_steps_ = io::read_json(run.dir / "result.json").at("env_steps").get<std::int64_t>();
    }
  }
  std::int64_t env_steps() const override { return env_steps_; }
  E begin_episode(data::Episode<E>& ep, Rng& rng) const override {
    return trainer_.begin_episode(ep, rng);
  }
  typename E::Action action(const data::Episode<E>& ep, bool deterministic, Rng& rng) override {
    return trainer_.action(ep, deterministic, rng);
  }
  ReturnStats evaluate(std::int64_t episodes, Rng rng) override {
    return trainer_.evaluate(episodes, rng);
  }
  ReturnStats final_evaluation(std::optional<std::int64_t> episodes) override {
    return trainer_.final_evaluation(episodes);
  }

 private:
  T trainer_;
  std::int64_t env_steps_ = 0;
};
}  // namespace trained_detail

/// The trained policy of a stage-2 run on E (pi^H's history depth D; env names E in run.json):
/// its final modules (checkpoint/ and result.json, a finished run) over the modules its stage-1
/// run holds, or, when `state` is given, the run's training state (an unfinished run's
/// state/, opened by the caller). `environment` carries the settings the run was made with (E's
/// defaults if none). `where_now`: as with_trainer's.
template <class E, std::size_t D>
std::unique_ptr<TrainedPolicy<E>> load_policy(const Stage2Run& run, std::string_view env,
                                              const E& environment = E(),
                                              std::string_view where_now = Stage2Run::kWhereNow,
                                              const io::Checkpoint* state = nullptr) {
  if (!state)
    for (const char* f : {"checkpoint", "result.json"})
      if (!std::filesystem::exists(run.dir / f))
        throw Error((run.dir / f).string() + " is missing: the run has not finished");
  std::unique_ptr<TrainedPolicy<E>> out;
  run.template with_trainer<E, D>(
      env,
      [&](auto type, const Stage1Modules* modules) {
        using T = typename decltype(type)::type;
        out = std::make_unique<trained_detail::PolicyOf<E, T>>(run, modules, environment, state);
      },
      where_now);
  return out;
}

}  // namespace apes::methods
