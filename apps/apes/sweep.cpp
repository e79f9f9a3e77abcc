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
#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "apes/algo/stage1_config.hpp"
#include "apes/algo/stage2_config.hpp"
#include "apes/core/file.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/io/json_file.hpp"
#include "apes/io/progress.hpp"
#include "apes/io/stage1_config.hpp"
#include "apes/io/stage2_config.hpp"
#include "apes/io/sweep_spec.hpp"
#include "apes/methods.hpp"
#include "command.hpp"
#include "environments.hpp"
#include "output.hpp"
#include "stages.hpp"

#ifdef APES_WITH_MPI
#include <mpi.h>
#endif

namespace apes::cli {
namespace {

namespace fs = std::filesystem;
using io::PlannedRun;

struct SweepOptions {
  std::string spec;
  std::string out;
  std::string preset;  // overrides the spec's
  int jobs = 0;        // 0: the default (see setup_sweep)
  bool dry_run = false;
};

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string timestamp() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", std::localtime(&t));
  return buf;
}

/// This executable's absolute path (the children run in DIR).
std::string self_path() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw Error("cannot find this executable: " + ec.message(), "/proc/self/exe");
  return p.string();
}

// ---------------------------------------------------------------------------------------------
// The plan: what the spec asks for, checked before anything runs.

io::SweepCatalog catalog() {
  io::SweepCatalog c;
  io::SweepCatalog::Env corridor{"corridor", {}};
  for (std::string_view t : CorridorMaze<>::transfer_task_names()) corridor.tasks.emplace_back(t);
  c.envs.push_back(corridor);
#ifdef APES_CLI_WITH_STACK
  io::SweepCatalog::Env stack{std::string(kStackName), {}};
  for (std::string_view t : kStackTransferTaskNames) stack.tasks.emplace_back(t);
  c.envs.push_back(stack);
#endif
  for (std::string_view name : methods::names(methods::All{})) {
    bool needs = false, flat = false;
    methods::with_method(methods::All{}, name, [&](auto tag) {
      using M = typename decltype(tag)::type;
      needs = methods::needs_stage1_v<M>;
      flat = M::flat_policy;
    });
    c.methods.push_back({std::string(name), needs, flat});
  }
  return c;
}

/// Builds every run's config as the child will (the env's or task's preset, then the spec's
/// overrides) so that a typo in an override is reported before the first run starts.
void check_overrides(const io::SweepSpec& spec, const std::vector<PlannedRun>& runs,
                     const io::SweepCatalog& catalog, const std::string& where) {
  const auto fail = [&](const std::string& what, const Error& e) {
    throw InputError(what + ": " + e.what(), where);
  };
  std::map<std::string, bool> stage1_checked, stage2_checked;  // per env; per group, task, prior
  for (const auto& r : runs) {
    if (r.stage == PlannedRun::Stage::one) {
      if (stage1_checked[r.env]) continue;
      stage1_checked[r.env] = true;
      try {
        io::Stage1ConfigFile cfg(stage1_preset(spec.preset, r.env));
        refuse_owned_keys(r.overrides, kStage1OwnedKeys, "stage1_set");
        io::apply_overrides(cfg, r.overrides, "stage1_set");
        if (auto problem = cfg.validate(r.env)) throw Error(*problem, "stage1_set");
        if (auto problem = cfg.size_problem()) throw Error(*problem, "stage1_set");
      } catch (const Error& e) {
        fail("stage1_set", e);
      }
      continue;
    }
    bool needs_prior = false;  // expand() checked that the method is in the catalog
    for (const auto& m : catalog.methods)
      if (m.name == r.method) needs_prior = m.needs_stage1;
    const std::string key =
        std::to_string(r.group) + "/" + r.task + "/" + (needs_prior ? "1" : "0");
    if (stage2_checked[key]) continue;
    stage2_checked[key] = true;
    const std::string name = "groups[" + std::to_string(r.group) + "].stage2_set";
    try {
      io::Stage2ConfigFile cfg(stage2_preset(spec.preset, r.task, needs_prior));
      refuse_owned_keys(r.overrides, kStage2OwnedKeys, name);
      io::apply_overrides(cfg, r.overrides, name);
      if (auto problem = cfg.validate()) throw Error(*problem, name);
      if (auto problem = cfg.size_problem()) throw Error(*problem, name);
      if (cfg.task != r.task) throw Error("the overrides change the task", name);
    } catch (const Error& e) {
      fail(name, e);
    }
  }
}

/// The child's command line (after the executable) for a run in DIR.
std::vector<std::string> command_of(const io::SweepSpec& spec, const PlannedRun& r, bool resume,
                                    bool overwrite) {
  std::vector<std::string> a{"--threads", std::to_string(spec.threads)};
  if (r.stage == PlannedRun::Stage::one) {
    a.insert(a.end(), {"bc", "--env", r.env});
  } else {
    a.insert(a.end(), {"transfer", "--env", r.env, "--task", r.task, "--method", r.method});
    if (!r.from.empty()) a.insert(a.end(), {"--from", r.from});
    if (r.pretrained_high_level) a.emplace_back("--pretrained-high-level");
  }
  a.insert(a.end(), {"--preset", spec.preset, "--seed", std::to_string(r.seed), "--out", r.id});
  for (const auto& o : r.overrides) a.insert(a.end(), {"--set", o});
  if (resume) a.emplace_back("--resume");
  if (overwrite) a.emplace_back("--overwrite");
  return a;
}

std::string shell_line(const std::vector<std::string>& args) {
  std::string s = "apes";
  for (const auto& a : args) {
    const bool plain = std::all_of(a.begin(), a.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || std::strchr("-_./=+@:,", c);
    });
    s += " " + (plain && !a.empty() ? a : "'" + a + "'");
  }
  return s;
}

std::string log_name(const std::string& id) {
  std::string s = id;
  std::replace(s.begin(), s.end(), '/', '_');
  return "logs/" + s + ".log";
}

/// The last non-empty line of a log (a failed run's error message), at most 300 characters.
std::string last_line(const fs::path& log) {
  std::ifstream in(log);
  std::string line, last;
  while (std::getline(in, line)) {
    if (const auto p = line.find_last_of('\r'); p != std::string::npos) line.erase(0, p + 1);
    if (line.find_first_not_of(" \t") != std::string::npos) last = line;
  }
  return last.size() > 300 ? last.substr(0, 300) + "..." : last;
}

// ---------------------------------------------------------------------------------------------
// Child processes.

/// Starts `exe args` in `cwd` with stdout and stderr appended to `log`; it dies with this process.
pid_t spawn(const std::string& exe, const std::vector<std::string>& args, const fs::path& cwd,
            const fs::path& log) {
  fs::create_directories((cwd / log).parent_path());
  {
    std::ofstream head(cwd / log, std::ios::app);
    head << "=== " << timestamp() << " pid " << getpid() << ": " << shell_line(args) << "\n";
    if (!head) throw Error("cannot write the log", (cwd / log).string());
  }
  std::vector<std::string> argv_text{exe};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : argv_text) argv.push_back(s.data());
  argv.push_back(nullptr);
  const std::string dir = cwd.string(), log_path = (cwd / log).string();
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw Error(std::string("fork failed: ") + std::strerror(errno), "apes sweep");
  if (pid == 0) {
    // The child: only async-signal-safe calls until exec.
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    const int fd = open(log_path.c_str(), O_WRONLY | O_APPEND | O_CREAT, 0644);
    const int null = open("/dev/null", O_RDONLY);
    if (fd < 0 || null < 0 || chdir(dir.c_str()) != 0) _exit(127);
    dup2(null, 0);
    dup2(fd, 1);
    dup2(fd, 2);
    execv(exe.c_str(), argv.data());
    const char msg[] = "apes sweep: cannot start the run (exec failed)\n";
    [[maybe_unused]] const auto n = write(2, msg, sizeof msg - 1);
    _exit(127);
  }
  return pid;
}

/// A child's exit code (128 + n when signal n ended it).
int exit_code(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 1;
}

volatile sig_atomic_t g_stop = 0;
void on_stop(int) { g_stop = 1; }

// ---------------------------------------------------------------------------------------------
// The sweep's state, shared by the local scheduler and MPI's rank 0.

enum class Status { pending, running, done, failed, skipped };
const char* status_name(Status s) {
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
  double started = 0;   // now_seconds() at launch
  double seconds = 0;   // wall time of this sweep's attempt
  std::string message;  // a failure's last log line, or why it was skipped
  nlohmann::json result;
};

class Sweep {
 public:
  Sweep(io::SweepSpec spec, std::vector<PlannedRun> plan, fs::path dir, int slots)
      : spec_(std::move(spec)), dir_(std::move(dir)), slots_(slots), exe_(self_path()) {
    for (auto& p : plan) {
      RunState r;
      r.plan = std::move(p);
      runs_.push_back(std::move(r));
    }
    for (auto& r : runs_) r.was_finished = fs::exists(dir_ / r.plan.id / "result.json");
    tty_ = isatty(fileno(stderr)) != 0;
    start_ = now_seconds();
  }

  const std::vector<RunState>& runs() const { return runs_; }
  std::size_t size() const { return runs_.size(); }
  const io::SweepSpec& spec() const { return spec_; }
  const fs::path& dir() const { return dir_; }
  const std::string& exe() const { return exe_; }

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
        event(r, "skipped");
        write_index();
      }
    }
    return std::nullopt;
  }
  bool all_settled() const {
    return std::all_of(runs_.begin(), runs_.end(), [](const auto& r) {
      return r.status != Status::pending && r.status != Status::running;
    });
  }
  bool any_pending() const {
    return std::any_of(runs_.begin(), runs_.end(),
                       [](const auto& r) { return r.status == Status::pending; });
  }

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
    r.started = now_seconds();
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
          code == 0 ? "exited 0 without result.json" : last_line(dir_ / log_name(r.plan.id));
    }
    if (r.status == Status::done && !r.was_finished) {
      auto& e = estimates_[class_of(r.plan)];
      e.first += seconds;
      e.second += 1;
    }
    event(r, r.status == Status::done ? (r.was_finished ? "finished earlier" : "done") : "FAILED");
    write_index();
  }

  /// Prints one line about a run (above the status line on a terminal).
  void event(const RunState& r, const char* what) {
    char head[64];
    std::snprintf(head, sizeof head, "[%zu/%zu] ",
                  count(Status::done) + count(Status::failed) + count(Status::skipped),
                  runs_.size());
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
    clear_status();
    std::fprintf(stderr, "%s\n", line.c_str());
    if (tty_) last_status_ = 0;  // redraw the status line under it
  }

  /// The status line: runs done / running / left, failures, elapsed, ETA.
  void status(bool force = false) {
    const double t = now_seconds();
    if (!force && t - last_status_ < (tty_ ? 0.5 : 60.0)) return;
    last_status_ = t;
    const std::size_t done = count(Status::done), running = count(Status::running),
                      failed = count(Status::failed) + count(Status::skipped);
    const std::size_t left = runs_.size() - done - running - failed;
    std::string s = "sweep " + spec_.name + ": " + std::to_string(done) + "/" +
                    std::to_string(runs_.size()) + " done, " + std::to_string(running) +
                    " running, " + std::to_string(left) + " left";
    if (failed > 0) s += ", " + std::to_string(failed) + " failed or skipped";
    s += "  elapsed " + io::format_duration(t - start_) + "  ETA " + io::format_duration(eta(t));
    if (tty_) {
      clear_status();
      std::fprintf(stderr, "%s", s.c_str());
      status_open_ = true;
    } else {
      std::fprintf(stderr, "%s\n", s.c_str());
    }
    std::fflush(stderr);
  }
  void clear_status() {
    if (status_open_) std::fprintf(stderr, "\r\033[K");
    status_open_ = false;
  }

  /// Seconds left: the estimated time of every unfinished run (the mean wall time of this sweep's
  /// finished runs of the same kind, env, task and method; else of the same stage and env; else of
  /// the same stage), spread over the slots. NaN until a run of each stage left has finished.
  double eta(double t) const {
    double work = 0;
    for (const auto& r : runs_) {
      if (r.status != Status::pending && r.status != Status::running) continue;
      double e = estimate(r.plan);
      if (!std::isfinite(e)) return std::nan("");
      if (r.status == Status::running) e = std::max(0.0, e - (t - r.started));
      work += e;
    }
    return work / std::max(1, slots_);
  }

  std::size_t count(Status s) const {
    return static_cast<std::size_t>(
        std::count_if(runs_.begin(), runs_.end(), [&](const auto& r) { return r.status == s; }));
  }

  /// DIR/sweep-<name>.json: the spec and every run's state (rewritten atomically).
  void write_index() const {
    nlohmann::json runs = nlohmann::json::array();
    for (const auto& r : runs_) {
      const auto& p = r.plan;
      nlohmann::json j{{"id", p.id},
                       {"stage", p.stage == PlannedRun::Stage::one ? 1 : 2},
                       {"env", p.env},
                       {"seed", p.seed},
                       {"status", status_name(r.status)},
                       {"log", log_name(p.id)}};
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
    nlohmann::json index{{"name", spec_.name},
                         {"spec", io::to_json(spec_)},
                         {"updated", timestamp()},
                         {"counts",
                          {{"runs", runs_.size()},
                           {"done", count(Status::done)},
                           {"running", count(Status::running)},
                           {"pending", count(Status::pending)},
                           {"failed", count(Status::failed)},
                           {"skipped", count(Status::skipped)}}},
                         {"runs", runs}};
    io::write_json(dir_ / ("sweep-" + spec_.name + ".json"), index);
  }

  /// A run that this sweep stopped (interrupted) goes back to pending.
  void stopped(std::size_t i) {
    runs_[i].status = Status::pending;
    write_index();
  }

 private:
  std::size_t index_of(const std::string& id) const {
    for (std::size_t i = 0; i < runs_.size(); ++i)
      if (runs_[i].plan.id == id) return i;
    throw Error("no run " + id, "apes sweep");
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

  io::SweepSpec spec_;
  fs::path dir_;
  int slots_;
  std::string exe_;
  std::vector<RunState> runs_;
  std::map<std::string, std::pair<double, double>> estimates_;  // class -> (seconds, runs)
  bool tty_ = false, status_open_ = false;
  double start_ = 0, last_status_ = 0;
};

// ---------------------------------------------------------------------------------------------
// MPI: rank 0 hands out runs; the other ranks run them.

#ifdef APES_WITH_MPI
enum Tag : int { kReady = 1, kAssign = 2, kStop = 3 };

void send_text(const std::string& text, int to, int tag) {
  MPI_Send(text.data(), static_cast<int>(text.size()), MPI_CHAR, to, tag, MPI_COMM_WORLD);
}
std::string recv_text(int from, int tag, MPI_Status* st) {
  MPI_Status probe;
  MPI_Probe(from, tag, MPI_COMM_WORLD, &probe);
  int n = 0;
  MPI_Get_count(&probe, MPI_CHAR, &n);
  std::string text(static_cast<std::size_t>(n), '\0');
  MPI_Recv(text.data(), n, MPI_CHAR, probe.MPI_SOURCE, probe.MPI_TAG, MPI_COMM_WORLD, st);
  return text;
}

/// A worker rank: asks rank 0 for a run, runs it, reports it (with its result.json), repeats.
int mpi_worker(int rank, const fs::path& dir, const std::string& exe) {
  nlohmann::json report = nlohmann::json::object();  // the first READY carries no result
  for (;;) {
    send_text(report.dump(), 0, kReady);
    MPI_Status st;
    MPI_Probe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &st);
    const std::string text = recv_text(0, st.MPI_TAG, &st);
    if (st.MPI_TAG == kStop) return 0;
    const nlohmann::json job = nlohmann::json::parse(text);
    const auto args = job.at("args").get<std::vector<std::string>>();
    const std::string id = job.at("id").get<std::string>();
    const double t0 = now_seconds();
    int code = 1;
    try {
      const pid_t pid = spawn(exe, args, dir, log_name(id));
      int status = 0;
      while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
      }
      code = exit_code(status);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "apes sweep (rank %d): %s\n", rank, e.what());
    }
    std::string result;
    if (code == 0) {
      std::ifstream in(dir / id / "result.json", std::ios::binary);
      std::ostringstream s;
      s << in.rdbuf();
      result = s.str();
    }
    report = {{"index", job.at("index")},
              {"exit_code", code},
              {"seconds", now_seconds() - t0},
              {"result", result}};
  }
}
#endif

// ---------------------------------------------------------------------------------------------
// The scheduler (without MPI, and rank 0 under MPI).

struct Local {
  pid_t pid = -1;
  std::size_t index = 0;
  double t0 = 0;
};

/// Runs the sweep: `local_slots` runs at a time in this process and, under MPI, one on each of
/// the `ranks - 1` worker ranks. Returns 130 when interrupted, else 0.
int schedule(Sweep& sweep, int local_slots, [[maybe_unused]] int ranks) {
  std::vector<Local> local;
#ifdef APES_WITH_MPI
  std::vector<int> waiting;           // worker ranks that asked for a run and have none
  std::map<int, std::size_t> remote;  // rank -> the run it runs
  int stopped_ranks = 0;
#endif
  bool interrupted = false;
  sweep.write_index();
  for (;;) {
    for (auto it = local.begin(); it != local.end();) {
      int status = 0;
      if (waitpid(it->pid, &status, WNOHANG) != it->pid) {
        ++it;
        continue;
      }
      const int code = exit_code(status);
      if (interrupted && code != 0)
        sweep.stopped(it->index);
      else
        sweep.finished(it->index, code, now_seconds() - it->t0);
      it = local.erase(it);
    }
#ifdef APES_WITH_MPI
    while (ranks > 1) {  // workers that report a run and ask for the next
      int flag = 0;
      MPI_Status st;
      MPI_Iprobe(MPI_ANY_SOURCE, kReady, MPI_COMM_WORLD, &flag, &st);
      if (!flag) break;
      const int from = st.MPI_SOURCE;
      const nlohmann::json report = nlohmann::json::parse(recv_text(from, kReady, &st));
      if (report.contains("index")) {
        remote.erase(from);
        sweep.finished(report["index"].get<std::size_t>(), report["exit_code"].get<int>(),
                       report["seconds"].get<double>(), report["result"].get<std::string>());
      }
      waiting.push_back(from);
    }
#endif
    if (g_stop && !interrupted) {
      interrupted = true;
      sweep.clear_status();
      std::fprintf(stderr,
                   "apes sweep: interrupted: ending the running runs (their training state "
                   "stays); run the same command again to resume\n");
      for (const auto& l : local) kill(l.pid, SIGTERM);
#ifdef APES_WITH_MPI
      if (ranks > 1) {  // the workers' runs die with them
        sweep.write_index();
        MPI_Abort(MPI_COMM_WORLD, 130);
      }
#endif
    }
    if (!interrupted) {
      while (static_cast<int>(local.size()) < local_slots) {
        const auto i = sweep.next_ready();
        if (!i) break;
        const auto args = sweep.command(*i);
        sweep.started(*i, 0);
        local.push_back({spawn(sweep.exe(), args, sweep.dir(), log_name(sweep.runs()[*i].plan.id)),
                         *i, now_seconds()});
      }
#ifdef APES_WITH_MPI
      while (!waiting.empty()) {
        const auto i = sweep.next_ready();
        if (!i) break;
        const int rank = waiting.back();
        waiting.pop_back();
        const nlohmann::json job{
            {"index", *i}, {"id", sweep.runs()[*i].plan.id}, {"args", sweep.command(*i)}};
        sweep.started(*i, rank);
        remote[rank] = *i;
        send_text(job.dump(), rank, kAssign);
      }
#endif
    }
    bool busy = !local.empty();
#ifdef APES_WITH_MPI
    busy = busy || !remote.empty();
#endif
    // Nothing runs and nothing more will start (a pending run waits only for a stage-1 run,
    // which is pending or running itself, so this means every run is settled).
    const bool over = !busy && (interrupted || !sweep.any_pending());
#ifdef APES_WITH_MPI
    if (over && ranks == 1) break;
    if (over) {
      for (int r : waiting) send_text("", r, kStop), ++stopped_ranks;
      waiting.clear();
      if (stopped_ranks >= ranks - 1) break;
    }
#else
    if (over) break;
#endif
    sweep.status();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  sweep.status(true);
  sweep.clear_status();
  std::fprintf(stderr, "\n");
  return interrupted ? 130 : 0;
}

/// The stage-2 results as mean ± std over seeds per env, task, method and variant, beside the
/// paper's; the stage-1 runs' cloning success.
void print_summary(const Sweep& sweep) {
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
void print_plan(const Sweep& sweep) {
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

int run_sweep(const SweepOptions& o) {
  if (o.out.empty()) throw UsageError("--out DIR is required");
  io::SweepSpec spec = io::load_sweep_spec(o.spec);
  if (!o.preset.empty()) {
    if (o.preset != "paper" && o.preset != "quick" && o.preset != "smoke")
      throw UsageError("--preset: unknown preset '" + o.preset +
                       "'; valid presets: paper, quick, smoke");
    spec.preset = o.preset;
  }
  const io::SweepCatalog known = catalog();
  std::vector<PlannedRun> plan = io::expand(spec, known, o.spec);
  check_overrides(spec, plan, known, o.spec);

  int rank = 0, ranks = 1;
#ifdef APES_WITH_MPI
  // Only under mpirun (or another launcher that sets these): a plain `apes sweep` of an MPI build
  // never touches MPI.
  const bool under_mpi =
      std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE") || std::getenv("PMIX_RANK");
  if (under_mpi) {
    MPI_Init(nullptr, nullptr);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  }
  struct Finalize {
    bool on;
    ~Finalize() {
      if (on) MPI_Finalize();
    }
  } finalize{under_mpi};
#endif
  const fs::path dir = fs::absolute(o.out);
  if (rank > 0) {
#ifdef APES_WITH_MPI
    return mpi_worker(rank, dir, self_path());
#endif
  }
  int slots = o.jobs;
  if (slots <= 0)
    slots = ranks > 1
                ? 1
                : std::max(1, static_cast<int>(std::thread::hardware_concurrency()) / spec.threads);
  Sweep sweep(spec, std::move(plan), dir, slots + (ranks - 1));
  if (o.dry_run) {
    print_plan(sweep);
    return 0;
  }
  fs::create_directories(dir);
  // DIR/.sweep.lock for the process's lifetime: two sweeps never run in one folder.
  const FolderLock lock(dir, ".sweep.lock", std::to_string(getpid()),
                        "another sweep is running in this folder");
  io::write_json(dir / ("spec-" + spec.name + ".json"), io::to_json(spec));
  std::fprintf(
      stderr, "apes sweep %s: %zu runs (%zu finished earlier) into %s, %d at a time%s\n",
      spec.name.c_str(), sweep.size(),
      static_cast<std::size_t>(std::count_if(sweep.runs().begin(), sweep.runs().end(),
                                             [](const auto& r) { return r.was_finished; })),
      dir.string().c_str(), slots + (ranks - 1),
      ranks > 1 ? (" on " + std::to_string(ranks) + " MPI ranks").c_str() : "");
  struct sigaction sa {};
  sa.sa_handler = on_stop;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  const int code = schedule(sweep, slots, ranks);
  print_summary(sweep);
  std::printf("\nindex: %s\n", (dir / ("sweep-" + spec.name + ".json")).string().c_str());
  if (code != 0) return code;
  const std::size_t bad = sweep.count(Status::failed) + sweep.count(Status::skipped);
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
