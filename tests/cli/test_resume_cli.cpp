// Durability, numerical faults and determinism of `apes bc` and `apes transfer` on the smoke
// preset (issue 9, sections 4-6):
// - a run killed with SIGKILL at a random moment after its first training-state checkpoint and
//   continued with --resume ends with the result.json, checkpoint/ and metrics.csv of an
//   uninterrupted run with the same seed, bit for bit, except the wall-clock fields (result.json's
//   train_seconds and wall_seconds, metrics.csv's seconds column);
// - --resume refuses a directory without a training state or with another config (exit 2), and
//   leaves a finished run as it is (exit 0); a stage-2 run refuses to resume (or to count as
//   finished) when the stage-1 run under its --from now holds other modules;
// - a NaN injected into a module stops training with a message naming the module, the loss and
//   the step, exit code 1, and the last training state still loads;
// - two runs with the same seed give the same result.json, another seed another.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../support/run_cli.hpp"
#include "apes/algo.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/io/checkpoint.hpp"
#include "apes/algo/stage1_config.hpp"
#include "apes/algo/stage2_config.hpp"
#include "apes/methods.hpp"
#include "apes/paper/corridor.hpp"

extern char** environ;

#ifdef APES_CLI
namespace {
using apes::test::cli;
using apes::test::has;
namespace fs = std::filesystem;
using apes::test::check_same_files;
using apes::test::file_bytes;
using apes::test::metrics_without_seconds;
using apes::test::quoted;
using apes::test::read_json;
using apes::test::without_wall_clock;

/// One scratch directory per process and name (ctest runs test cases in parallel processes).
fs::path resume_scratch(const std::string& name) {
  return apes::test::scratch("resume-" + name + "-" + std::to_string(getpid()));
}

/// Starts `apes <args>` with one OpenMP thread, its output into `log`; returns its pid.
pid_t spawn_apes(const std::vector<std::string>& args, const fs::path& log) {
  std::vector<std::string> env_text{"OMP_NUM_THREADS=1"};
  for (char** e = environ; *e != nullptr; ++e)
    if (std::string(*e).rfind("OMP_NUM_THREADS=", 0) != 0) env_text.emplace_back(*e);
  std::vector<char*> envp, argv{const_cast<char*>(APES_CLI)};
  for (auto& e : env_text) envp.push_back(e.data());
  envp.push_back(nullptr);
  std::vector<std::string> a = args;
  for (auto& s : a) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&files, 1, 2);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, APES_CLI, &files, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&files);
  REQUIRE(rc == 0);
  return pid;
}

/// Runs `apes <args>` (its output into `log`) and sends it `sig` `delay` after `ready()` first
/// holds; returns its wait status.
template <class Ready>
int run_and_signal(const std::vector<std::string>& args, const fs::path& log, Ready ready,
                   std::chrono::milliseconds delay, int sig) {
  const pid_t pid = spawn_apes(args, log);
  int status = 0;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (!ready()) {
    REQUIRE(waitpid(pid, &status, WNOHANG) == 0);  // still running, not ready yet
    REQUIRE(std::chrono::steady_clock::now() < give_up);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  std::this_thread::sleep_for(delay);
  kill(pid, sig);
  REQUIRE(waitpid(pid, &status, 0) == pid);
  return status;
}

/// Runs `apes <args>` and SIGKILLs it `delay` after DIR/state/manifest.json first exists.
/// Returns true when the kill hit a running process (false: it had finished first).
bool run_and_kill(const std::vector<std::string>& args, const fs::path& dir,
                  std::chrono::milliseconds delay) {
  const int status = run_and_signal(
      args, dir.string() + ".log", [&] { return fs::exists(dir / "state" / "manifest.json"); },
      delay, SIGKILL);
  return WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
}

/// Kills the run at a random moment within the first `fraction` of `seconds` after its first
/// training state, retrying with shorter delays if it finished first; then resumes it.
void kill_and_resume(const std::vector<std::string>& args, const std::string& resume_args,
                     const fs::path& dir, double seconds) {
  std::random_device device;
  std::mt19937 gen(device());
  double limit_ms = 700.0 * seconds;  // 70% of the uninterrupted run's training time
  for (int attempt = 0;; ++attempt) {
    fs::remove_all(dir);
    const auto delay = std::chrono::milliseconds(
        static_cast<long>(std::uniform_real_distribution<double>(0, limit_ms)(gen)));
    INFO("SIGKILL " << delay.count() << " ms after the first training state (attempt " << attempt
                    << ")");
    if (run_and_kill(args, dir, delay)) {
      CHECK(!fs::exists(dir / "result.json"));
      std::cout << "killed " << delay.count() << " ms after the first training state of "
                << dir.filename() << "\n";
      break;
    }
    REQUIRE(attempt < 5);
    limit_ms /= 2;
  }
  const auto r = cli(resume_args + " --resume");
  INFO(r.out);
  REQUIRE(r.code == 0);
  CHECK(has(r.out, "resuming at"));
  // The summary's rate counts only the steps made after the resume, and says where it resumed.
  std::smatch m;
  REQUIRE(std::regex_search(r.out, m, std::regex("resuming at (?:env step|update) ([0-9]+)")));
  if (m[1] != "0") CHECK(has(r.out, ", resumed at " + m[1].str() + ")"));
  fs::remove(dir.string() + ".log");
}

std::vector<std::string> split_args(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

using E = apes::CorridorMaze<>;
using Stage1Trainer = apes::methods::trainer_for<apes::Stage1, E, apes::paper::CorridorPolicy,
                                                 apes::methods::Stage1Priors>::type;

/// A smoke stage-1 run for the stage-2 tests of this process.
const fs::path& resume_bc_run() {
  static const fs::path dir = [] {
    auto d = resume_scratch("bc-from");
    REQUIRE(cli("bc --preset smoke --seed 2 --out " + quoted(d)).code == 0);
    return d;
  }();
  return dir;
}

}  // namespace

TEST_CASE("apes bc killed at a random moment and resumed ends as an uninterrupted run") {
  const auto whole = resume_scratch("bc-whole"), cut = resume_scratch("bc-cut");
  const std::string common = "bc --preset smoke --seed 6 --out ";
  REQUIRE(cli(common + quoted(whole)).code == 0);
  const auto expected = read_json(whole / "result.json");
  kill_and_resume(split_args(common + cut.string()), common + quoted(cut), cut,
                  expected.at("train_seconds").get<double>());
  CHECK(without_wall_clock(read_json(cut / "result.json")) == without_wall_clock(expected));
  CHECK(file_bytes(cut / "attention.json") == file_bytes(whole / "attention.json"));
  check_same_files(cut / "checkpoint", whole / "checkpoint");
  fs::remove_all(whole);
  fs::remove_all(cut);
}

TEST_CASE("apes transfer killed at a random moment and resumed ends as an uninterrupted run") {
  const auto whole = resume_scratch("tr-whole"), cut = resume_scratch("tr-cut");
  for (const char* method : {"apes", "rec-sac"}) {
    INFO(method);
    const std::string common = std::string("transfer --task sparse-2 --method ") + method +
                               " --preset smoke --seed 5 --from " + resume_bc_run().string() + " --out ";
    fs::remove_all(whole);
    REQUIRE(cli(common + quoted(whole)).code == 0);
    const auto expected = read_json(whole / "result.json");
    kill_and_resume(split_args(common + cut.string()), common + quoted(cut), cut,
                    expected.at("wall_seconds").get<double>());
    CHECK(without_wall_clock(read_json(cut / "result.json")) == without_wall_clock(expected));
    CHECK(metrics_without_seconds(cut / "metrics.csv") ==
          metrics_without_seconds(whole / "metrics.csv"));
    check_same_files(cut / "checkpoint", whole / "checkpoint");
  }
  fs::remove_all(whole);
  fs::remove_all(cut);
}

TEST_CASE("resuming refuses a run without a training state or with another config") {
  const auto dir = resume_scratch("refuse"), bare = resume_scratch("refuse-bare");
  const std::string bc = "bc --preset smoke --seed 1 --out ";
  REQUIRE(cli(bc + quoted(dir)).code == 0);
  const std::string result = file_bytes(dir / "result.json");

  // A finished run: nothing to do, nothing rewritten.
  auto r = cli(bc + quoted(dir) + " --resume");
  CHECK(r.code == 0);
  CHECK(has(r.out, "is finished"));
  CHECK(file_bytes(dir / "result.json") == result);

  // Another config (a key, or the seed) than the run's.
  r = cli(bc + quoted(dir) + " --resume --set lr=0.001");
  CHECK(r.code == 2);
  CHECK(has(r.out, "differs from this command's at key 'lr'"));
  r = cli("bc --preset smoke --seed 2 --out " + quoted(dir) + " --resume");
  CHECK(r.code == 2);
  CHECK(has(r.out, "key 'seed'"));
  CHECK(file_bytes(dir / "result.json") == result);

  // A run made before a key existed (mask_form, here taken out of its config.json) counts as
  // made with the key's default, and with nothing else.
  {
    auto saved = read_json(dir / "config.json");
    REQUIRE(saved.erase("mask_form") == 1);
    std::ofstream(dir / "config.json") << saved.dump(2);
  }
  r = cli(bc + quoted(dir) + " --resume");
  CHECK(r.code == 0);
  CHECK(has(r.out, "is finished"));
  r = cli(bc + quoted(dir) + " --resume --set mask_form=softmax");
  CHECK(r.code == 2);
  CHECK(has(r.out, "differs from this command's at key 'mask_form'"));

  // A directory with the run's config but no training state; and no run directory at all.
  fs::create_directories(bare);
  fs::copy_file(dir / "config.json", bare / "config.json");
  fs::copy_file(dir / "env.json", bare / "env.json");  // the environment's settings
  r = cli(bc + quoted(bare) + " --resume");
  CHECK(r.code == 2);
  CHECK(has(r.out, "holds no training-state checkpoint"));
  r = cli(bc + quoted(bare / "missing") + " --resume");
  CHECK(r.code == 2);
  CHECK(has(r.out, "config.json"));

  // Stage 2: another method than the run's.
  const auto tr = resume_scratch("refuse-tr");
  const std::string transfer = "transfer --task sparse-2 --preset smoke --seed 1 --from " +
                               quoted(resume_bc_run()) + " --out " + quoted(tr);
  REQUIRE(cli(transfer + " --method apes").code == 0);
  r = cli(transfer + " --method apes-h1 --resume");
  CHECK(r.code == 2);
  CHECK(has(r.out, "run.json differs from this command's at key 'method'"));
  r = cli(transfer + " --method apes --resume");
  CHECK(r.code == 0);
  CHECK(has(r.out, "is finished"));
  for (const auto& d : {dir, bare, tr}) fs::remove_all(d);
}

TEST_CASE("resuming a stage-2 run refuses another stage-1 run's modules under the same --from") {
  const auto from = resume_scratch("fp-from"), tr = resume_scratch("fp-tr");
  REQUIRE(cli("bc --preset smoke --seed 3 --out " + quoted(from)).code == 0);
  const std::string transfer = "transfer --task sparse-2 --preset smoke --seed 1 --method apes "
                               "--from " + quoted(from) + " --out " + quoted(tr);
  REQUIRE(cli(transfer).code == 0);
  const auto run = read_json(tr / "run.json");
  const auto result = read_json(tr / "result.json");
  const std::string fingerprint = run.at("from_checkpoint").get<std::string>();
  CHECK(fingerprint.rfind("fnv1a64:", 0) == 0);
  CHECK(fingerprint.size() == 8 + 16);
  CHECK(result.at("from_checkpoint") == fingerprint);
  // The same stage-1 run: a finished stage-2 run stays finished.
  auto r = cli(transfer + " --resume");
  CHECK(r.code == 0);
  CHECK(has(r.out, "is finished"));

  // Stage 1 made again into the same folder with another seed: other modules, same path.
  REQUIRE(cli("bc --preset smoke --seed 4 --overwrite --out " + quoted(from)).code == 0);
  const std::string stage2_result = file_bytes(tr / "result.json");
  r = cli(transfer + " --resume");
  INFO(r.out);
  CHECK(r.code == 2);
  CHECK(has(r.out, "run.json differs from this command's at key 'from_checkpoint'"));
  CHECK(file_bytes(tr / "result.json") == stage2_result);

  // A run made before run.json recorded the fingerprint is resumed without the check.
  auto old_run = run;
  old_run.erase("from_checkpoint");
  std::ofstream(tr / "run.json") << old_run.dump(2);
  r = cli(transfer + " --resume");
  CHECK(r.code == 0);
  CHECK(has(r.out, "records no stage-1 fingerprint"));
  for (const auto& d : {from, tr}) fs::remove_all(d);
}

TEST_CASE("a NaN in a prior stops apes bc naming the module, the loss and the update") {
  const auto dir = resume_scratch("nan-bc");
  // The prior is poisoned right after the training state of update 40 (the first at or after 30).
  const auto r = cli("bc --preset smoke --seed 4 --out " + quoted(dir) + " --inject-nan 30");
  INFO(r.out);
  CHECK(r.code == 1);
  CHECK(has(r.out, "numerical fault in prior apes: KL = nan"));
  CHECK(has(r.out, "at update 41"));
  CHECK(has(r.out, "the last good training state is in"));
  CHECK(!fs::exists(dir / "result.json"));
  // The last good training state loads into a trainer of the run's config and is finite.
  apes::Stage1Config cfg;
  apes::io::load_config(dir / "config.json", cfg);
  Stage1Trainer t(cfg);
  t.load_state(apes::io::Checkpoint::open(dir / "state", {"apes.stage1-state", 1, "corridor"}));
  CHECK(t.updates() == 40);
  for (const auto* p : t.prior<0>().parameters()) CHECK(p->value.allFinite());
  fs::remove_all(dir);
}

TEST_CASE("a NaN in a critic stops apes transfer naming the module, the loss and the step") {
  const auto dir = resume_scratch("nan-tr");
  const auto r = cli("transfer --task sparse-2 --method apes --preset smoke --seed 4 --from " +
                     quoted(resume_bc_run()) + " --out " + quoted(dir) + " --inject-nan 300");
  INFO(r.out);
  CHECK(r.code == 1);
  CHECK(has(r.out, "numerical fault in critic: loss = nan"));
  CHECK(has(r.out, "(env step "));
  CHECK(!fs::exists(dir / "result.json"));
  apes::Stage1Config bc;
  apes::io::load_config(resume_bc_run() / "config.json", bc);
  apes::Stage2Config cfg;
  apes::io::load_config(dir / "config.json", cfg);
  const auto modules = apes::Stage1Modules::of(bc, resume_bc_run() / "checkpoint");
  apes::paper::CorridorTransfer<apes::methods::Apes> t(cfg, E::transfer_task("sparse-2"), &modules);
  t.load_state(apes::io::Checkpoint::open(dir / "state", {"apes.stage2-state", 1, "corridor"}));
  CHECK(t.env_steps() >= 300);  // the first episode end at or after env step 300
  CHECK(t.env_steps() < 360);
  for (const auto* p : t.critic().parameters()) CHECK(p->value.allFinite());
  fs::remove_all(dir);
}

TEST_CASE("apes bc gives a bit-identical result.json for a seed and another for another seed") {
  const auto a = resume_scratch("det-a"), b = resume_scratch("det-b"), c = resume_scratch("det-c");
  const std::string bc = "bc --preset smoke --out ";
  REQUIRE(cli(bc + quoted(a) + " --seed 8").code == 0);
  REQUIRE(cli(bc + quoted(b) + " --seed 8").code == 0);
  REQUIRE(cli(bc + quoted(c) + " --seed 9").code == 0);
  const auto ra = read_json(a / "result.json"), rb = read_json(b / "result.json"),
             rc = read_json(c / "result.json");
  CHECK(without_wall_clock(ra) == without_wall_clock(rb));
  CHECK(ra.at("final_nll") != rc.at("final_nll"));
  CHECK(ra.at("priors") != rc.at("priors"));
  for (const auto& d : {a, b, c}) fs::remove_all(d);
}

// Issue 33: SIGINT and SIGTERM, --overwrite stopped before its first state, metrics.csv rebuilt,
// --from compared as a folder.

TEST_CASE("SIGINT and SIGTERM stop a run saying where its last good state is and how to resume") {
  const auto dir = resume_scratch("sigint");
  const std::string args =
      "--threads 1 transfer --method rec-sac --preset smoke --seed 2 "
      "--set env_steps=30000 --set checkpoint_every=1000 --out " +
      dir.string();
  const fs::path log = dir.string() + ".log";
  for (const int sig : {SIGINT, SIGTERM}) {
    INFO("signal " << sig);
    fs::remove_all(dir);
    const int status = run_and_signal(
        split_args(args), log, [&] { return fs::exists(dir / "state" / "manifest.json"); },
        std::chrono::milliseconds(50), sig);
    const std::string out = file_bytes(log);
    INFO(out);
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 128 + sig);
    CHECK(has(out, sig == SIGINT ? "apes: interrupted (SIGINT); " : "apes: stopped (SIGTERM); "));
    CHECK(has(out, "the last good training state is in " + (dir / "state").string() +
                       " ({\"env_steps\":"));
    CHECK(has(out, "continue with the same command and --resume"));
    CHECK(!fs::exists(dir / "result.json"));
  }
  const auto r = cli(args + " --resume");
  INFO(r.out);
  CHECK(r.code == 0);
  CHECK(has(r.out, "resuming at env step"));
  fs::remove_all(dir);
  fs::remove(log);
}

TEST_CASE(
    "a replacement (--overwrite) stopped before its first state leaves the old run unchanged") {
  const auto dir = resume_scratch("overwrite-stop");
  REQUIRE(cli("bc --preset smoke --seed 1 --out " + quoted(dir)).code == 0);
  const std::string config = file_bytes(dir / "config.json"),
                    result = file_bytes(dir / "result.json");
  const fs::path log = dir.string() + ".log";
  // The quick preset with no training state until the end: the replacement is stopped long
  // before it could replace anything.
  const auto staging_config = [&] {
    for (const auto& e : fs::directory_iterator(dir.parent_path()))
      if (e.path().filename().string().rfind("." + dir.filename().string() + ".new-", 0) == 0)
        return fs::exists(e.path() / "config.json");
    return false;
  };
  const int status = run_and_signal(
      split_args("--threads 1 bc --preset quick --seed 5 --set checkpoint_every=0 --overwrite "
                 "--out " +
                 dir.string()),
      log, staging_config, std::chrono::milliseconds(100), SIGTERM);
  const std::string out = file_bytes(log);
  INFO(out);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 128 + SIGTERM);
  CHECK(has(out, "no training state was written yet; the earlier run in " + dir.string() +
                     " is unchanged"));
  CHECK(file_bytes(dir / "config.json") == config);
  CHECK(file_bytes(dir / "result.json") == result);
  // The next --overwrite removes the stopped replacement's folder and replaces the run.
  REQUIRE(cli("bc --preset smoke --seed 6 --overwrite --out " + quoted(dir)).code == 0);
  CHECK(!staging_config());
  CHECK(read_json(dir / "config.json").at("seed") == 6);
  fs::remove_all(dir);
  fs::remove(log);
}

TEST_CASE("resuming rebuilds a metrics.csv cut short from the rows its training state holds") {
  const auto dir = resume_scratch("metrics-short");
  const std::string args = "transfer --method rec-sac --preset smoke --seed 3 --out " + quoted(dir);
  REQUIRE(cli(args).code == 0);
  const std::string metrics = file_bytes(dir / "metrics.csv");
  REQUIRE(metrics.size() > 200);
  // A power loss after the last training state: the result is gone, the CSV lost rows.
  fs::remove(dir / "result.json");
  apes::test::write_text(dir / "metrics.csv", metrics.substr(0, 100));
  const auto r = cli(args + " --resume");
  INFO(r.out);
  REQUIRE(r.code == 0);
  // The same rows (the last one, after the last state, written again), no NUL padding.
  const fs::path original = dir.string() + ".csv";
  apes::test::write_text(original, metrics);
  CHECK(metrics_without_seconds(dir / "metrics.csv") == metrics_without_seconds(original));
  CHECK(file_bytes(dir / "metrics.csv").find('\0') == std::string::npos);
  fs::remove_all(dir);
  fs::remove(original);
}

TEST_CASE("resuming compares --from as a folder, not as text") {
  const fs::path& from = resume_bc_run();
  const auto tr = resume_scratch("from-folder");
  const std::string transfer =
      "transfer --task sparse-2 --preset smoke --seed 1 --method apes-h1 "
      "--out " +
      quoted(tr) + " --from ";
  REQUIRE(cli(transfer + quoted(from)).code == 0);
  const fs::path relative = fs::relative(from, fs::current_path());
  for (const std::string& same :
       {from.string() + "/", (from.parent_path() / "." / from.filename()).string(),
        relative.string()}) {
    const auto r = cli(transfer + quoted(fs::path(same)) + " --resume");
    INFO(same << "\n" << r.out);
    CHECK(r.code == 0);
    CHECK(has(r.out, "is finished"));
  }
  // Another folder is still another stage-1 run.
  const auto other = resume_scratch("from-other");
  fs::copy(from, other, fs::copy_options::recursive);
  const auto r = cli(transfer + quoted(other) + " --resume");
  CHECK(r.code == 2);
  CHECK(has(r.out, "run.json differs from this command's at key 'from'"));
  for (const auto& d : {tr, other}) fs::remove_all(d);
}

TEST_CASE("two processes never write one run folder: the second names the first") {
  const auto dir = resume_scratch("two-processes");
  const fs::path log = dir.string() + ".log";
  const pid_t first = spawn_apes(
      split_args("bc --preset quick --seed 7 --set checkpoint_every=0 --out " + dir.string()), log);
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::minutes(2);
  while (!fs::exists(dir / "config.json")) {
    int status = 0;
    REQUIRE(waitpid(first, &status, WNOHANG) == 0);
    REQUIRE(std::chrono::steady_clock::now() < give_up);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  const std::string holder = "pid " + std::to_string(first) + ": apes bc, since ";
  for (const char* how : {"--overwrite", "--resume"}) {
    const auto r = cli("bc --preset quick --seed 7 --set checkpoint_every=0 " + std::string(how) +
                       " --out " + quoted(dir));
    INFO(how << "\n" << r.out);
    CHECK(r.code == 2);
    CHECK(has(r.out, "another apes process is using this run folder"));
    CHECK(has(r.out, holder));
  }
  kill(first, SIGTERM);
  int status = 0;
  REQUIRE(waitpid(first, &status, 0) == first);
  CHECK(WIFEXITED(status));
  CHECK(read_json(dir / "config.json").at("seed") == 7);
  fs::remove_all(dir);
  fs::remove(log);
}
#endif
