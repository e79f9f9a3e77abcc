// The body of `apes transfer` (stage 2) as a template over the environment E and the history
// depth D of pi^H and the critic. transfer.cpp instantiates it for CorridorMaze (depth 24) and
// transfer_stack.cpp, compiled only with the Stack domain, for the Bullet Stack domain (depth 5),
// so that transfer.cpp includes no Bullet header.
//
// run_transfer_on<E, D>(o) writes o.out/config.json, run.json, metrics.csv, state/ (the training
// state, for --resume), checkpoint/ and, last, result.json, and returns result.json.
#pragma once

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "apes/algo.hpp"
#include "apes/algo/stage1_config.hpp"
#include "apes/algo/stage2_config.hpp"
#include "apes/core.hpp"
#include "apes/core/file.hpp"
#include "apes/core/hash.hpp"
#include "apes/env.hpp"
#include "apes/io/json_file.hpp"
#include "apes/io/progress.hpp"
#include "apes/methods.hpp"
#include "apes/paper/presets.hpp"
#include "command.hpp"
#include "environments.hpp"
#include "output.hpp"
#include "resume.hpp"
#include "run_files.hpp"
#include "stages.hpp"

namespace apes::cli {

/// The training-state entry holding metrics.csv's rows (stage 2).
inline constexpr const char* kMetricsEntry = "metrics_csv";

namespace transfer_detail {

/// The kind of a stage-2 run's training state on `env` (DIR/state), for writing and reading it.
inline io::CheckpointKind state_kind(const std::string& env) {
  return {"apes.stage2-state", 1, env};
}

inline Stage2Config make_config(const TransferOptions& o, bool with_prior) {
  Stage2Config cfg;
  try {
    cfg = Stage2Config(paper::stage2_preset(o.preset, o.task, with_prior));
    if (!o.config.empty()) {
      io::load_config(o.config, cfg);
      check_config_preset(o.config, io::to_json(cfg), o.preset);
    }
    refuse_owned_keys(o.overrides, kStage2OwnedKeys, "command line");
    if (!o.overrides.empty()) io::apply_overrides(cfg, o.overrides);
    if (o.seed_given) cfg.seed = o.seed;
    if (cfg.task != o.task)
      throw Error("the config's task '" + cfg.task + "' is not --task '" + o.task + "'",
                  o.config.empty() ? "config" : o.config);
    if (auto problem = cfg.validate())
      throw Error(*problem, o.config.empty() ? "config" : o.config);
    if (auto problem = cfg.size_problem())
      throw Error(*problem, o.config.empty() ? "config" : o.config);
  } catch (const Error& e) {
    throw UsageError(e.what());
  }
  if (cfg.alpha_lr == 0)
    std::fprintf(stderr,
                 "apes transfer: warning: alpha_lr is 0: a SAC temperature stays initial_alpha\n");
  return cfg;
}

/// The stage-1 run's modules (methods::stage1_modules), its problems as usage errors of --from.
inline Stage1Modules stage1_modules(const std::filesystem::path& dir, const std::string& env) {
  try {
    return methods::stage1_modules(dir, env);
  } catch (const Error& e) {
    throw UsageError(std::string("--from ") + e.what());
  }
}

using methods::stage1_fingerprint;

/// --resume of a stage-2 run: its run.json must be this command's. --from is compared as a folder
/// (DIR/, ./DIR and an absolute path to DIR are the same run), its modules by the fingerprint. A
/// run made before stage-2 runs recorded their stage-1 fingerprint is accepted without that check
/// (said on stderr).
/// `unrecorded`: what a run whose run.json has no env_settings was made with, where the
/// environment records every run's settings (EnvironmentSettings::kUnrecorded; "" where it does
/// not: such a run is compared as it is).
inline void check_same_run(const std::filesystem::path& out, nlohmann::json command,
                           std::string_view unrecorded = "") {
  nlohmann::json saved;  // read once for both checks; check_same reports an unreadable file
  try {
    saved = io::read_json(out / "run.json");
  } catch (const Error&) {
  }
  if (!unrecorded.empty() && command.contains("env_settings") && saved.is_object() &&
      !saved.contains("env_settings"))
    throw UsageError("--resume: " + (out / "run.json").string() +
                     " records no env_settings, so the run was made with " +
                     std::string(unrecorded) + ", not this command's " +
                     command["env_settings"].dump() + "; resume with the run's original settings");
  if (command.contains("from_checkpoint") &&
      !command["from_checkpoint"].get<std::string>().empty() && saved.is_object()) {
    if (!saved.contains("from_checkpoint")) {
      std::fprintf(stderr,
                   "apes transfer: %s records no stage-1 fingerprint (made by an older apes); "
                   "not checking that its stage-1 modules are --from's\n",
                   (out / "run.json").string().c_str());
      command.erase("from_checkpoint");
    }
    std::error_code ec;
    if (saved.contains("from") && saved["from"].is_string() &&
        std::filesystem::equivalent(saved["from"].get<std::string>(),
                                    command["from"].get<std::string>(), ec))
      command["from"] = saved["from"];
  }
  check_same(out, "run.json", command);
}

/// metrics.csv: a header, then one row per progress report, written at once (write(2)) and
/// synced before every training state that counts it (sync(), which returns the rows for the
/// state). A resumed run rewrites the file with the rows its training state holds (`rows`; a state
/// of an older apes holds only their byte count, `keep`, and the file is cut back to it) and
/// appends. The rows are kept in memory too: the file's folder may be renamed under it
/// (--overwrite, output.hpp), the open file follows.
class Metrics {
 public:
  explicit Metrics(const std::filesystem::path& path, std::optional<std::uintmax_t> keep = {},
                   std::optional<std::vector<std::uint8_t>> rows = {})
      : path_(path) {
    if (rows) {
      write_file_atomically(path, *rows);
      text_.assign(rows->begin(), rows->end());
    } else if (keep) {
      std::error_code ec;
      const auto size = std::filesystem::file_size(path, ec);
      if (ec || size < *keep)
        throw InputError("metrics.csv holds " + (ec ? std::string("no") : std::to_string(size)) +
                             " bytes, the training state counts " + std::to_string(*keep) +
                             " (cut short by a crash); the rows cannot be rebuilt from this "
                             "state: start the run again with --overwrite",
                         path.string());
      std::filesystem::resize_file(path, *keep, ec);
      if (ec)
        throw Error("cannot cut the file back to the checkpoint: " + ec.message(), path.string());
      const auto bytes = read_file_bytes(path);
      text_.assign(bytes.begin(), bytes.end());
    }
    const bool append = rows || keep;
    fd_ =
        ::open(path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC | (append ? O_APPEND : O_TRUNC), 0644);
    if (fd_ < 0)
      throw Error(std::string("cannot write the file: ") + std::strerror(errno), path.string());
    if (!append)
      write(
          "env_steps,updates,episodes,seconds,train_return,eval_return,critic_loss,q_mean,"
          "kl_prior,kl_uniform,alpha,ratio_mean,target_mean\n");
  }
  Metrics(const Metrics&) = delete;
  Metrics& operator=(const Metrics&) = delete;
  ~Metrics() { ::close(fd_); }
  /// The bytes the file holds.
  std::uintmax_t bytes() const { return text_.size(); }
  /// Makes the rows durable (fsync) and returns them, for the training state that counts them.
  std::span<const std::uint8_t> sync() const {
    if (::fsync(fd_) != 0)
      throw Error(std::string("cannot sync the file: ") + std::strerror(errno), path_.string());
    return {reinterpret_cast<const std::uint8_t*>(text_.data()), text_.size()};
  }
  void row(const Stage2Progress& p) {
    const Stage2Losses& l = *p.losses;
    char buf[512];
    std::snprintf(
        buf, sizeof buf, "%lld,%lld,%lld,%.3f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n",
        static_cast<long long>(p.env_steps), static_cast<long long>(p.updates),
        static_cast<long long>(p.episodes), p.seconds, p.train_return, p.eval_return, l.critic,
        l.q_mean, l.kl_prior, l.kl_uniform, l.alpha, l.ratio_mean, l.target_mean);
    write(buf);
  }

 private:
  void write(const std::string& text) {
    std::size_t done = 0;
    while (done < text.size()) {
      const auto n = ::write(fd_, text.data() + done, text.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0)
        throw Error(std::string("cannot write the file: ") + std::strerror(errno), path_.string());
      done += static_cast<std::size_t>(n);
    }
    text_ += text;
  }
  std::filesystem::path path_;
  int fd_ = -1;
  std::string text_;  // every byte of the file
};

/// --from's environment settings against this run's, where E records every run's settings
/// (EnvironmentSettings::kAlwaysRecorded: CorridorMaze, whose stage-1 DIR/env.json is absent
/// exactly for kUnrecorded's settings). Stage 2 takes its settings from --env-set, not from the
/// stage-1 run, so a stage-1 run made under other settings (a run made before CorridorMaze's
/// literal "0, otherwise" became the default, say) would be transferred into another environment
/// without a word. Without --env-set that is refused, naming both; with --env-set it is the
/// user's choice, said on stderr.
template <class E>
void check_stage1_settings(const std::string& from, const nlohmann::json& settings,
                           bool env_set_given) {
  if constexpr (EnvironmentSettings<E>::kAlwaysRecorded) {
    const std::filesystem::path file = std::filesystem::path(from) / "env.json";
    nlohmann::json stage1;  // null: no env.json, so kUnrecorded's settings
    if (std::filesystem::exists(file)) {
      try {
        stage1 = io::read_json(file);
      } catch (const Error& e) {
        throw UsageError(std::string("--from ") + e.what());
      }
    }
    if (stage1 == settings) return;
    const auto describe = [](const nlohmann::json& j) {
      return j.is_null() ? std::string(EnvironmentSettings<E>::kUnrecorded) : j.dump();
    };
    if (env_set_given) {
      std::fprintf(stderr,
                   "apes transfer: note: the stage-1 run %s was made with %s; this run uses %s "
                   "(--env-set)\n",
                   from.c_str(), describe(stage1).c_str(), describe(settings).c_str());
      return;
    }
    throw UsageError("--from " + from + ": the stage-1 run was made with " + describe(stage1) +
                     (stage1.is_null() ? " (it has no env.json)" : " (its env.json)") +
                     ", but this run would use the defaults " + describe(settings) +
                     "; give --env-set to choose: the stage-1 run's settings, or these on purpose");
  }
}

}  // namespace transfer_detail

/// Stage 2 of method M on environment E (named o.env) with pi^H's and the critic's history depth
/// D; o.task is a transfer task of E.
template <class E, std::size_t D, class M>
nlohmann::json transfer_on(const TransferOptions& o) {
  Stage2Config cfg = transfer_detail::make_config(o, methods::needs_stage1_v<M>);
  if (o.pretrained_high_level) cfg.pretrained_high_level = true;
  if (cfg.pretrained_high_level && M::flat_policy)
    throw UsageError("--pretrained-high-level: method " + o.method +
                     " has a flat policy, no high level to take from stage 1");
  const bool needs_stage1 = methods::needs_stage1_v<M> || cfg.pretrained_high_level;
  Stage1Modules modules;
  FolderLock from_lock;  // nobody writes the stage-1 run while its modules are read
  if (needs_stage1) {
    if (o.from.empty())
      throw UsageError("method " + o.method +
                       (cfg.pretrained_high_level ? " with --pretrained-high-level" : "") +
                       " reuses stage-1 modules: give the stage-1 run with --from BCDIR");
    if (std::filesystem::is_directory(o.from))
      from_lock = FolderLock::shared(o.from, kRunLockFile,
                                     "--from: an apes process is writing this stage-1 run; wait "
                                     "for it to end");
    modules = transfer_detail::stage1_modules(o.from, o.env);
  }
  const std::filesystem::path dir(o.out);
  const io::CheckpointKind state_kind = transfer_detail::state_kind(o.env);
  // The environment the trainer copies for every episode: E's defaults and --env-set.
  const E environment = EnvironmentSettings<E>::make(o.env_sets, o.env);
  if (needs_stage1)
    transfer_detail::check_stage1_settings<E>(o.from, EnvironmentSettings<E>::json(environment),
                                              !o.env_sets.empty());
  nlohmann::json run_info = {
      {"method", o.method},
      {"env", o.env},
      {"task", o.task},
      {"from", needs_stage1 ? o.from : std::string()},
      {"from_checkpoint",
       needs_stage1 ? transfer_detail::stage1_fingerprint(o.from) : std::string()}};
  // Recorded (and checked by --resume) when given, or always where E records every run's
  // (EnvironmentSettings::kAlwaysRecorded); a run on settings that record nothing keeps the run
  // file it had before --env-set existed.
  if (const nlohmann::json settings = EnvironmentSettings<E>::json(environment);
      !settings.is_null() && (EnvironmentSettings<E>::kAlwaysRecorded || !o.env_sets.empty()))
    run_info["env_settings"] = settings;
  // The trainer is built from the command's options either way (the same construction); a
  // resumed run then replaces its whole state with the saved one.
  methods::Transfer<E, M, D> trainer(cfg, E::transfer_task(o.task),
                                     needs_stage1 ? &modules : nullptr, environment);
  // The files the method loaded were checked as it loaded them; the rest of the run too.
  if (needs_stage1) verify_checksums(o.from, "--from");
  from_lock = FolderLock();
  Output output = Output::open(dir, RunKind::stage2, o.resume, o.overwrite);
  std::optional<std::uintmax_t> metrics_kept;
  std::optional<std::vector<std::uint8_t>> metrics_rows;
  StopMessage stop;
  if (o.resume) {
    check_same_config(dir, cfg);
    transfer_detail::check_same_run(dir, run_info, EnvironmentSettings<E>::kUnrecorded);
    if (finished(dir, "transfer")) return io::read_json(dir / "result.json");
    const io::Checkpoint state = open_state(dir, state_kind);
    try {
      trainer.load_state(state);
      metrics_kept = state.info().at("metrics_bytes").get<std::uintmax_t>();
      if (state.has(kMetricsEntry)) metrics_rows = state.read_bytes(kMetricsEntry);
    } catch (const std::exception& e) {
      throw UsageError(std::string("--resume: cannot load the training state: ") + e.what());
    }
    std::fprintf(stderr, "stage 2: resuming at env step %lld of %lld from %s\n",
                 static_cast<long long>(trainer.env_steps()), static_cast<long long>(cfg.env_steps),
                 (dir / kStateFolder).string().c_str());
    stop.set(last_state_note(dir, state.info().dump()));
  } else {
    start_fresh(output);
    io::save_config(output.path() / "config.json", cfg);
    io::write_json(output.path() / "run.json", run_info);
    stop.set(no_state_yet(output));
  }

  transfer_detail::Metrics metrics(output.path() / "metrics.csv", metrics_kept,
                                   std::move(metrics_rows));
  io::ProgressOptions po;
  po.label = "stage 2 " + o.method;
  po.unit = "env steps";
  po.first_step = trainer.env_steps();  // a resumed run's rate counts the steps it makes
  io::Progress progress(cfg.env_steps, po);
  try {
    trainer.train(
        [&](const Stage2Progress& p) {
          metrics.row(p);
          progress.set("return", p.train_return);
          if (std::isfinite(p.eval_return)) progress.set("eval", p.eval_return);
          progress.set("Q", p.losses->q_mean);
          if (methods::has_prior_v<M>) progress.set("kl0", p.losses->kl_prior);
          progress.update(p.env_steps);
        },
        [&] {
          const auto rows = metrics.sync();  // the rows are on disk before the state counts them
          write_state(output, state_kind, trainer,
                      {{"env_steps", trainer.env_steps()},
                       {"updates", trainer.updates()},
                       {"metrics_bytes", metrics.bytes()}},
                      stop, [&](io::CheckpointWriter& w) { w.add_bytes(kMetricsEntry, rows); });
          if (o.inject_nan > 0 && trainer.env_steps() >= o.inject_nan)
            trainer.critic().online(0).parameters().back()->value(0, 0) = NAN;  // Q_1's bias
        });
  } catch (const Error& e) {
    throw fault_with_state(e, output);
  }
  progress.finish();
  training_done(output, stop);
  const std::filesystem::path out = output.path();
  const Stage2Result r = trainer.result();
  trainer.save_checkpoint(out / "checkpoint");

  nlohmann::json result;
  result["method"] = o.method;
  result["env"] = o.env;
  result["task"] = o.task;
  result["seed"] = cfg.seed;
  result["preset"] = cfg.preset;
  result["from"] = needs_stage1 ? o.from : std::string();
  result["from_checkpoint"] = run_info["from_checkpoint"];
  result["pretrained_high_level"] = cfg.pretrained_high_level;
  result["env_steps"] = r.env_steps;
  result["updates"] = r.updates;
  result["episodes"] = r.episodes;
  result["wall_seconds"] = r.train_seconds;
  result["return_mean"] = r.return_mean;
  result["return_std"] = r.return_std;
  result["success_rate"] = r.success_rate;
  result["eval_episodes"] = r.eval_episodes;
  result["eval_deterministic"] = cfg.eval_deterministic;
  nlohmann::json curve = nlohmann::json::array();
  for (const auto& [steps, ret] : r.curve) curve.push_back({steps, ret});
  result["curve"] = curve;
  double pm = 0, ps = 0;
  if (paper_result(o.method, o.task, pm, ps)) result["paper"] = {{"mean", pm}, {"std", ps}};
  io::write_json(out / "result.json", result);

  if (!o.quiet_table) {
    std::printf("\nstage 2: %s on %s %s (%s, seed %llu): %lld env steps, %lld updates, %.1f s\n",
                o.method.c_str(), o.env.c_str(), o.task.c_str(), cfg.preset.c_str(),
                static_cast<unsigned long long>(cfg.seed), static_cast<long long>(r.env_steps),
                static_cast<long long>(r.updates), r.train_seconds);
    std::printf("return over %lld episodes: %.3f +- %.3f (success %.2f)",
                static_cast<long long>(r.eval_episodes), r.return_mean, r.return_std,
                r.success_rate);
    if (result.contains("paper")) std::printf("; paper %.2f +- %.2f", pm, ps);
    std::printf("\nwrote %s/{config.json, run.json, metrics.csv, result.json, checkpoint/}\n",
                out.string().c_str());
  }
  return result;
}

/// Stage 2 of the method o.method on environment E (named o.env) with history depth D.
template <class E, std::size_t D>
nlohmann::json run_transfer_on(const TransferOptions& o) {
  if (o.out.empty()) throw UsageError("--out DIR is required");
  bool known = false;
  for (std::string_view t : E::transfer_task_names()) known = known || t == o.task;
  if (!known)
    throw UsageError("unknown task '" + o.task + "' for environment '" + o.env +
                     "'; valid tasks: " + join(E::transfer_task_names()));
  nlohmann::json result;
  try {
    methods::with_method(methods::All{}, o.method, [&](auto tag) {
      result = transfer_on<E, D, typename decltype(tag)::type>(o);
    });
  } catch (const Error& e) {
    if (std::string(e.what()).find("unknown method") != std::string::npos)
      throw UsageError(e.what());
    throw;
  }
  return result;
}

}  // namespace apes::cli
