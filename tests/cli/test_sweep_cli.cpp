// `apes sweep` (issue 7, section 1; issue 9's sweep-spec cases) on the smoke preset:
// - every run of a spec runs, one stage-1 run per env and seed serves every method that reuses it,
//   and each run's result equals the same command typed by hand;
// - started again, a finished sweep trains nothing and changes no result;
// - SIGKILLed mid-way (its runs die with it) and started again, it ends with the results of an
//   uninterrupted sweep;
// - a run that fails is reported, the runs that need it are skipped, the exit code is 1;
// - bad specs (malformed, unknown key, wrong type, duplicate runs, unknown names, bad overrides)
//   exit 2 with one line naming the problem, before anything runs;
// - two sweeps never run in one folder.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../support/run_cli.hpp"

extern char** environ;

#ifdef APES_CLI
namespace {
using apes::test::cli;
using apes::test::has;
namespace fs = std::filesystem;
using apes::test::quoted;
using apes::test::read_json;
using apes::test::without_wall_clock;

fs::path sweep_scratch(const std::string& name) {
  return apes::test::scratch("sweep-" + name + "-" + std::to_string(getpid()));
}

fs::path write_spec(const fs::path& dir, const std::string& name, const std::string& text) {
  fs::create_directories(dir);
  apes::test::remove_at_exit(dir);
  const fs::path p = dir / (name + ".json");
  std::ofstream(p) << text;
  return p;
}

// Stage 1, APES (reuses it) and RecSAC (does not) on sparse-2, one seed; a stage-1-only group.
const char* kSpec = R"({
  "name": "t",
  "preset": "smoke",
  "seeds": [0],
  "groups": [
    {"env": "corridor", "tasks": ["sparse-2"], "methods": ["apes", "rec-sac"]},
    {"env": "corridor", "seeds": [1]}
  ]
})";
const std::vector<std::string> kRuns{"bc/corridor/seed-0", "bc/corridor/seed-1",
                                     "corridor/sparse-2/apes/seed-0",
                                     "corridor/sparse-2/rec-sac/seed-0"};

std::string bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

/// A finished sweep of kSpec in `dir` (made once per test process).
const fs::path& reference_sweep() {
  static const fs::path dir = [] {
    const fs::path d = sweep_scratch("reference");
    const fs::path spec = write_spec(d.string() + "-spec", "t", kSpec);
    const auto r = cli("sweep " + quoted(spec) + " --out " + quoted(d) + " --jobs 2");
    INFO(r.out);
    REQUIRE(r.code == 0);
    return d;
  }();
  return dir;
}

nlohmann::json comparable(const fs::path& result) {
  auto j = without_wall_clock(read_json(result));
  j.erase("from");  // a path, relative to the sweep folder or as typed
  return j;
}

TEST_CASE("apes sweep runs every run of a spec and shares one stage-1 run per seed") {
  const fs::path& d = reference_sweep();
  for (const auto& id : kRuns) {
    INFO(id);
    CHECK(fs::exists(d / id / "result.json"));
    std::string log = id;
    std::replace(log.begin(), log.end(), '/', '_');
    CHECK(fs::exists(d / "logs" / (log + ".log")));
  }
  // APES reuses stage 1 of its seed, given relative to the sweep folder; RecSAC needs none.
  CHECK(read_json(d / "corridor/sparse-2/apes/seed-0/run.json")["from"] == "bc/corridor/seed-0");
  CHECK(read_json(d / "corridor/sparse-2/rec-sac/seed-0/run.json")["from"] == "");
  const auto index = read_json(d / "sweep-t.json");
  CHECK(index["counts"]["runs"] == 4);
  CHECK(index["counts"]["done"] == 4);
  REQUIRE(index["runs"].size() == 4);
  for (const auto& r : index["runs"]) {
    CHECK(r["status"] == "done");
    CHECK(r["result"]["seed"] == r["seed"]);
  }
  CHECK(index["runs"][2]["result"]["method"] == "apes");

  // The same commands typed by hand give the same results, bit for bit.
  const fs::path by_hand = sweep_scratch("by-hand");
  REQUIRE(cli("bc --env corridor --preset smoke --seed 0 --out " + quoted(by_hand / "bc")).code ==
          0);
  CHECK(without_wall_clock(read_json(by_hand / "bc/result.json")) ==
        without_wall_clock(read_json(d / "bc/corridor/seed-0/result.json")));
  REQUIRE(cli("transfer --env corridor --task sparse-2 --method apes --preset smoke --seed 0 "
              "--from " +
              quoted(by_hand / "bc") + " --out " + quoted(by_hand / "apes"))
              .code == 0);
  CHECK(comparable(by_hand / "apes/result.json") ==
        comparable(d / "corridor/sparse-2/apes/seed-0/result.json"));
  fs::remove_all(by_hand);
}

TEST_CASE("apes sweep started again on a finished sweep trains nothing and changes no result") {
  const fs::path& d = reference_sweep();
  std::vector<std::string> before;
  for (const auto& id : kRuns) before.push_back(bytes(d / id / "result.json"));
  const fs::path spec = write_spec(sweep_scratch("again-spec"), "t", kSpec);
  const auto r = cli("sweep " + quoted(spec) + " --out " + quoted(d));
  INFO(r.out);
  REQUIRE(r.code == 0);
  CHECK(has(r.out, "4 runs (4 finished earlier)"));
  CHECK(has(r.out, "finished earlier  corridor/sparse-2/apes/seed-0"));
  for (std::size_t i = 0; i < kRuns.size(); ++i)
    CHECK(bytes(d / kRuns[i] / "result.json") == before[i]);
  const auto index = read_json(d / "sweep-t.json");
  for (const auto& run : index["runs"]) CHECK(run["finished_earlier"] == true);
  // --dry-run lists the runs as finished and runs nothing.
  const auto dry = cli("sweep " + quoted(spec) + " --out " + quoted(d) + " --dry-run");
  CHECK(dry.code == 0);
  CHECK(has(dry.out,
            "finished   apes --threads 1 transfer --env corridor --task sparse-2 "
            "--method apes --from bc/corridor/seed-0 --preset smoke --seed 0 --out "
            "corridor/sparse-2/apes/seed-0 --resume"));
}

TEST_CASE("apes sweep starts again a run that stopped before its first training state") {
  const fs::path d = sweep_scratch("restart");
  fs::copy(reference_sweep(), d, fs::copy_options::recursive);
  // The RecSAC run as a kill before its first state leaves it: its config and run.json only.
  const fs::path run = d / "corridor/sparse-2/rec-sac/seed-0";
  for (const char* f : {"result.json", "metrics.csv", "state", "checkpoint"})
    fs::remove_all(run / f);
  const fs::path spec = write_spec(sweep_scratch("restart-spec"), "t", kSpec);
  const auto r = cli("sweep " + quoted(spec) + " --out " + quoted(d));
  INFO(r.out);
  REQUIRE(r.code == 0);
  CHECK(has(bytes(d / "logs" / "corridor_sparse-2_rec-sac_seed-0.log"), "--overwrite"));
  CHECK(comparable(run / "result.json") ==
        comparable(reference_sweep() / "corridor/sparse-2/rec-sac/seed-0" / "result.json"));
  fs::remove_all(d);
}

/// Starts `apes sweep ...` with its output into `log`; returns its pid.
pid_t spawn_sweep(const std::vector<std::string>& args, const fs::path& log) {
  std::vector<std::string> a{APES_CLI, "sweep"};
  a.insert(a.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : a) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&files, 1, 2);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, APES_CLI, &files, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  REQUIRE(rc == 0);
  return pid;
}

/// The live (not zombie) children of process `parent`.
std::vector<pid_t> children_of(pid_t parent) {
  std::vector<pid_t> pids;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    // /proc/PID/stat: "pid (comm) state ppid ..."; comm may hold spaces, so parse after ')'.
    const std::string stat = bytes(e.path() / "stat");
    const auto close = stat.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(stat.substr(close + 1));
    char state = 0;
    pid_t ppid = 0;
    rest >> state >> ppid;
    if (ppid == parent && state != 'Z') pids.push_back(std::stoi(name));
  }
  return pids;
}

bool alive(pid_t pid) {
  const std::string stat = bytes(fs::path("/proc") / std::to_string(pid) / "stat");
  const auto close = stat.rfind(')');
  return close != std::string::npos && close + 2 < stat.size() && stat[close + 2] != 'Z';
}

TEST_CASE(
    "apes sweep killed mid-way and started again ends with an uninterrupted sweep's results") {
  const fs::path& reference = reference_sweep();
  const fs::path d = sweep_scratch("killed");
  const fs::path spec = write_spec(sweep_scratch("killed-spec"), "t", kSpec);
  apes::test::remove_at_exit(d.string() + ".log");
  const pid_t pid =
      spawn_sweep({spec.string(), "--out", d.string(), "--jobs", "1"}, d.string() + ".log");
  // Kill it once the first stage-2 run has written a training state (or, on a fast machine,
  // once it has finished: the sweep is still mid-way then).
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  int status = 0;
  while (!fs::exists(d / "corridor/sparse-2/apes/seed-0/state/manifest.json")) {
    REQUIRE(waitpid(pid, &status, WNOHANG) == 0);
    REQUIRE(std::chrono::steady_clock::now() < give_up);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  const std::vector<pid_t> runs = children_of(pid);
  CHECK(!runs.empty());
  kill(pid, SIGKILL);
  REQUIRE(waitpid(pid, &status, 0) == pid);
  // Its runs die with it.
  for (const pid_t run : runs) {
    for (int i = 0; i < 500 && alive(run); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    CHECK(!alive(run));
  }
  CHECK(!fs::exists(d / "corridor/sparse-2/rec-sac/seed-0/result.json"));

  const auto r = cli("sweep " + quoted(spec) + " --out " + quoted(d) + " --jobs 2");
  INFO(r.out);
  REQUIRE(r.code == 0);
  for (const auto& id : kRuns) {
    INFO(id);
    CHECK(comparable(d / id / "result.json") == comparable(reference / id / "result.json"));
  }
  fs::remove_all(d);
}

TEST_CASE("apes sweep reports a failed run, skips the runs that need it and exits 1") {
  const fs::path d = sweep_scratch("failed");
  fs::create_directories(d / "bc/corridor");
  std::ofstream(d / "bc/corridor/seed-0") << "a file where the stage-1 run's folder goes\n";
  const fs::path spec = write_spec(sweep_scratch("failed-spec"), "t", kSpec);
  const auto r = cli("sweep " + quoted(spec) + " --out " + quoted(d) + " --jobs 2");
  INFO(r.out);
  CHECK(r.code == 1);
  CHECK(has(r.out, "FAILED  bc/corridor/seed-0"));
  // The run's own error line, not CLI11's "Run with --help" after it.
  CHECK(!has(r.out, "seed-0: Run with --help"));
  CHECK(has(r.out, "FAILED  bc/corridor/seed-0: apes bc: error:"));
  CHECK(has(r.out,
            "skipped  corridor/sparse-2/apes/seed-0: its stage-1 run bc/corridor/seed-0 "
            "failed"));
  CHECK(has(r.out, "2 run(s) failed or were skipped"));
  // The runs that do not need it are done.
  CHECK(fs::exists(d / "corridor/sparse-2/rec-sac/seed-0/result.json"));
  CHECK(fs::exists(d / "bc/corridor/seed-1/result.json"));
  const auto index = read_json(d / "sweep-t.json");
  CHECK(index["counts"]["failed"] == 1);
  CHECK(index["counts"]["skipped"] == 1);
  CHECK(index["counts"]["done"] == 2);
  fs::remove_all(d);
}

TEST_CASE("apes sweep refuses a bad spec with one line and exit code 2, before anything runs") {
  const fs::path dir = sweep_scratch("bad-specs");
  const fs::path out = dir / "out";
  struct Case {
    const char* what;
    std::string text;
    const char* message;
  };
  const std::string group = R"({"env": "corridor", "tasks": ["sparse-2"], "methods": ["apes"]})";
  const std::vector<Case> cases{
      {"malformed JSON", R"({"name": "x", "groups": [)", "line 1"},
      {"an empty file", "", "the file is empty"},
      {"an unknown key", R"({"name": "x", "seed": [0], "groups": [)" + group + "]}",
       "unknown key \"seed\""},
      {"a wrong type", R"({"name": "x", "seeds": "0", "groups": [)" + group + "]}", "seeds"},
      {"no groups", R"({"name": "x", "groups": []})", "groups"},
      {"a name that is a path", R"({"name": "../x", "groups": [)" + group + "]}",
       "name: '../x' is not a plain name"},
      {"duplicate runs", R"({"name": "x", "groups": [)" + group + "," + group + "]}",
       "groups[1] repeats the run corridor/sparse-2/apes/seed-0 of groups[0]"},
      {"a repeated seed", R"({"name": "x", "seeds": [0, 0], "groups": [)" + group + "]}",
       "seeds[1]: 0 is already seeds[0]"},
      {"an unknown method",
       R"({"name": "x", "groups": [{"env": "corridor", "tasks": ["sparse-2"], "methods": ["apex"]}]})",
       "groups[0].methods[0]: unknown method 'apex'; valid methods: apes"},
      {"an unknown task",
       R"({"name": "x", "groups": [{"env": "corridor", "tasks": ["sparse-3"], "methods": ["apes"]}]})",
       "groups[0].tasks[0]: unknown task 'sparse-3' for environment 'corridor'"},
      {"an unknown env",
       R"({"name": "x", "groups": [{"env": "maze", "tasks": ["sparse-2"], "methods": ["apes"]}]})",
       "groups[0].env: unknown environment 'maze'"},
      {"a flat method with a pretrained high level",
       R"({"name": "x", "groups": [{"env": "corridor", "tasks": ["sparse-2"], "methods": ["rec-sac"], "pretrained_high_level": true}]})",
       "method 'rec-sac' has a flat policy"},
      {"a bad stage-2 override",
       R"({"name": "x", "groups": [{"env": "corridor", "tasks": ["sparse-2"], "methods": ["apes"], "stage2_set": ["q_lrr=1e-4"]}]})",
       "groups[0].stage2_set"},
      {"a stage-2 override out of range",
       R"({"name": "x", "groups": [{"env": "corridor", "tasks": ["sparse-2"], "methods": ["apes"], "stage2_set": ["retrace_lambda=2"]}]})",
       "retrace_lambda"},
      {"a bad stage-1 override",
       R"({"name": "x", "stage1_set": ["batch=-1"], "groups": [)" + group + "]}", "stage1_set"},
      {"a key that the command line owns",
       R"({"name": "x", "stage1_set": ["preset=paper"], "groups": [)" + group + "]}",
       "stage1_set: the key \"preset\" is the command line's"},
      {"a network too large to allocate",
       R"({"name": "x", "groups": [{"env": "corridor", "tasks": ["sparse-2"], "methods": ["apes"], "stage2_set": ["critic_hidden=[60000,60000]"]}]})",
       "\"critic_hidden\" asks for about"},
      {"a stage-1 group with tasks",
       R"({"name": "x", "groups": [{"env": "corridor", "tasks": ["sparse-2"]}]})",
       "a group without methods asks for stage-1 runs only"},
      {"a group's stage-1 settings without a stage-1 tag",
       R"({"name": "x", "groups": [{"env": "corridor", "stage1_set": ["alpha_m=1"]}]})",
       "groups[0].stage1_set: a group's own stage-1 settings need a stage1_tag"},
      {"one stage-1 tag with two settings",
       R"({"name": "x", "groups": [{"env": "corridor", "stage1_tag": "a", "stage1_set": ["alpha_m=1"]}, {"env": "corridor", "stage1_tag": "a", "stage1_set": ["alpha_m=0.01"]}]})",
       "two groups give the stage-1 runs of bc/corridor@a/seed-0 other stage1_set overrides"},
      {"a bad stage-1 override of a tagged group",
       R"({"name": "x", "groups": [{"env": "corridor", "stage1_tag": "a", "stage1_set": ["alpha_mm=1"]}]})",
       "alpha_mm"},
      {"a stage-1 tag that is a path",
       R"({"name": "x", "groups": [{"env": "corridor", "stage1_tag": "../a"}]})",
       "stage1_tag: '../a' is not a plain name"},
      {"from_seed in a stage-1 group",
       R"({"name": "x", "groups": [{"env": "corridor", "from_seed": 1}]})",
       "groups[0].from_seed: a group without methods makes no transfers"},
      {"a negative from_seed",
       R"({"name": "x", "groups": [{"env": "corridor", "tasks": ["sparse-2"], "methods": ["apes"], "from_seed": -2}]})",
       "from_seed"},
  };
  for (const auto& c : cases) {
    INFO(c.what);
    const fs::path spec = write_spec(dir, "spec", c.text);
    const auto r = cli("sweep " + quoted(spec) + " --out " + quoted(out));
    INFO(r.out);
    CHECK(r.code == 2);
    CHECK(has(r.out, "apes sweep: error: "));
    CHECK(has(r.out, c.message));
    CHECK(has(r.out, spec.string()));
    CHECK(!fs::exists(out));
  }
  const auto missing = cli("sweep " + quoted(dir / "none.json") + " --out " + quoted(out));
  CHECK(missing.code == 2);
  CHECK(has(missing.out, "none.json"));
  CHECK(!fs::exists(out));
  fs::remove_all(dir);
}

TEST_CASE("a sweep with tagged stage-1 settings transfers every seed from the seed it names") {
  // The paper's protocol (docs/fidelity.md, section 5): stage 1 at other settings in its own
  // folders, then every stage-2 seed from one stage-1 run.
  const fs::path dir = sweep_scratch("protocol");
  const fs::path spec = write_spec(dir.string() + "-spec", "p", R"({
    "name": "p", "preset": "smoke", "seeds": [0, 1],
    "groups": [
      {"env": "corridor", "stage1_tag": "alpha-1", "stage1_set": ["alpha_m=1"]},
      {"env": "corridor", "tasks": ["sparse-2"], "methods": ["apes", "rec-sac"], "tag": "one",
       "stage1_tag": "alpha-1", "stage1_set": ["alpha_m=1"], "from_seed": 1}
    ]})");
  const auto r = cli("sweep " + quoted(spec) + " --out " + quoted(dir) + " --jobs 2");
  INFO(r.out);
  REQUIRE(r.code == 0);
  for (const char* s : {"0", "1"}) {
    const fs::path bc = dir / "bc" / "corridor@alpha-1" / (std::string("seed-") + s);
    CHECK(read_json(bc / "config.json")["alpha_m"] == 1.0);
    CHECK(read_json(bc / "result.json")["seed"] == std::stoi(s));
    // both seeds' APES runs transfer from seed 1's stage-1 run, with their own stage-2 seed
    const fs::path apes = dir / "corridor/sparse-2/apes@one" / (std::string("seed-") + s);
    CHECK(read_json(apes / "run.json")["from"] == "bc/corridor@alpha-1/seed-1");
    CHECK(read_json(apes / "result.json")["seed"] == std::stoi(s));
    CHECK(read_json(dir / "corridor/sparse-2/rec-sac@one" / (std::string("seed-") + s) /
                    "run.json")["from"] == "");
  }
  CHECK(!fs::exists(dir / "bc" / "corridor"));  // no untagged stage-1 run was asked for
  const auto index = read_json(dir / "sweep-p.json");
  CHECK(index["runs"][0]["stage1_tag"] == "alpha-1");
  fs::remove_all(dir);
}

TEST_CASE("two sweeps never run in one folder") {
  const fs::path d = sweep_scratch("locked");
  fs::create_directories(d);
  const int fd = open((d / ".sweep.lock").c_str(), O_RDWR | O_CREAT, 0644);
  REQUIRE(fd >= 0);
  REQUIRE(flock(fd, LOCK_EX | LOCK_NB) == 0);
  const std::string pid = std::to_string(getpid());
  REQUIRE(write(fd, pid.data(), pid.size()) == static_cast<ssize_t>(pid.size()));
  const fs::path spec = write_spec(sweep_scratch("locked-spec"), "t", kSpec);
  const auto r = cli("sweep " + quoted(spec) + " --out " + quoted(d));
  close(fd);
  INFO(r.out);
  CHECK(r.code == 2);
  CHECK(has(r.out, "another sweep is running in this folder (pid " + pid + ")"));
  CHECK(!fs::exists(d / "bc"));
  fs::remove_all(d);
}

#ifdef APES_SWEEPS_DIR
TEST_CASE("every committed sweep spec (sweeps/*.json) is valid and lists its runs") {
  // The specs are what users start the paper's tables with: a key a later change renamed, a method
  // removed or an override the presets no longer take must fail here, not hours into a sweep.
  const fs::path out = sweep_scratch("committed");
  int specs = 0;
  for (const auto& f : fs::directory_iterator(APES_SWEEPS_DIR)) {
    if (f.path().extension() != ".json") continue;
    std::ifstream in(f.path());
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
#ifndef APES_CLI_WITH_STACK
    if (has(text, "\"stack\"")) continue;  // the Stack domain is not built in
#endif
    INFO(f.path());
    const auto r = cli("sweep " + quoted(f.path()) + " --out " + quoted(out) + " --dry-run");
    INFO(r.out);
    CHECK(r.code == 0);
    CHECK(has(r.out, " runs; they run in "));
    CHECK(!has(r.out, "finished "));  // an empty folder: every run is new
    ++specs;
  }
  CHECK(specs >= 5);
  CHECK(!fs::exists(out / "bc"));  // a dry run trains nothing
  fs::remove_all(out);
}
#endif

}  // namespace
#endif

#if defined(APES_CLI) && defined(APES_MPIEXEC)
namespace {
TEST_CASE("apes sweep under mpirun -n 2 gives the results of the same sweep without MPI") {
  namespace fs = std::filesystem;
  const fs::path& reference = reference_sweep();
  const fs::path d = sweep_scratch("mpi");
  const fs::path spec = write_spec(sweep_scratch("mpi-spec"), "t", kSpec);
  // Loopback only; as root (CI) OpenMPI wants to be told; two ranks on however many cores.
  std::string cmd = std::string("OMP_NUM_THREADS=1 '") + APES_MPIEXEC + "' -n 2 --oversubscribe " +
                    (getuid() == 0 ? "--allow-run-as-root " : "") + "--mca btl self,tcp " +
                    "--mca btl_tcp_if_include lo '" + APES_CLI + "' sweep " + quoted(spec) +
                    " --out " + quoted(d) + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  std::string out;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  const int status = pclose(p);
  INFO(cmd << "\n" << out);
  REQUIRE(WIFEXITED(status));
  REQUIRE(WEXITSTATUS(status) == 0);
  CHECK(has(out, "on 2 MPI ranks"));
  const auto index = read_json(d / "sweep-t.json");
  CHECK(index["counts"]["done"] == 4);
  int on_rank_1 = 0;
  for (const auto& r : index["runs"]) on_rank_1 += r.value("rank", 0) == 1 ? 1 : 0;
  CHECK(on_rank_1 >= 1);  // the worker rank ran some
  for (const auto& id : kRuns) {
    INFO(id);
    CHECK(comparable(d / id / "result.json") == comparable(reference / id / "result.json"));
  }
  fs::remove_all(d);
}
}  // namespace
#endif
