// Bad input to the `apes` command (docs/robustness.md, issue 9 section 2): every case exits with
// code 2 and one line naming the problem and the place (the file, the key, the folder), never
// crashes, and leaves the files of an earlier good run as they were. Cases already covered by
// test_cli.cpp and test_transfer_cli.cpp (unknown env, task, method and preset of `apes expert`
// and `apes transfer`, --set retrace_lambda=2, a --from folder that does not exist or is not a
// stage-1 run) are not repeated here.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "../support/run_cli.hpp"

#ifdef APES_CLI
namespace {
using apes::test::cli;
using apes::test::quoted;

namespace fs = std::filesystem;
using apes::test::file_bytes;
using apes::test::has;
using apes::test::scratch;
using apes::test::write_text;

/// Runs `apes <args>` and checks the answer to bad input: exit code 2, the error on the first
/// line, holding every one of `parts`, at most one more line (a pointer to --help), no crash.
void expect_bad(const std::string& args, const std::vector<std::string>& parts) {
  const auto r = cli(args);
  INFO("apes " << args << "\n" << r.out);
  CHECK(r.code == 2);
  const std::string first = r.out.substr(0, r.out.find('\n'));
  CHECK(first.find("error: ") != std::string::npos);
  for (const auto& p : parts) CHECK(first.find(p) != std::string::npos);
  std::size_t lines = 0;
  for (char c : r.out) lines += c == '\n';
  CHECK(lines <= 2);
  CHECK(r.out.find("unexpected error") == std::string::npos);
  CHECK(r.out.find("terminate") == std::string::npos);
}

/// A scratch folder for this process (ctest runs test cases in parallel processes).
fs::path work(const std::string& name) {
  auto d = scratch("bad-input-" + name + "-" + std::to_string(getpid()));
  fs::create_directories(d);
  return d;
}

/// Folders removed when the process ends.
struct Scratches {
  std::vector<fs::path> dirs;
  ~Scratches() {
    std::error_code ec;
    for (const auto& d : dirs) fs::remove_all(d, ec);
  }
};
Scratches& scratches() {
  static Scratches s;
  return s;
}

/// One finished smoke stage-1 run, shared by the tests of one process.
const fs::path& bad_input_bc_run() {
  static const fs::path dir = [] {
    auto d = scratch("bad-input-bc-" + std::to_string(getpid()));
    scratches().dirs.push_back(d);
    const auto r = cli("bc --preset smoke --seed 4 --out " + quoted(d));
    REQUIRE(r.code == 0);
    return d;
  }();
  return dir;
}

/// A copy of the stage-1 run to damage (in a folder of its own, removed at exit).
fs::path bc_copy(const std::string& name) {
  const fs::path d = work(name) / "bc";
  scratches().dirs.push_back(d.parent_path());
  fs::copy(bad_input_bc_run(), d, fs::copy_options::recursive);
  return d;
}

/// Holds DIR/.run.lock as a running apes would, for the lifetime of the object.
struct HeldLock {
  int fd;
  explicit HeldLock(const fs::path& dir, const std::string& holder) {
    fs::create_directories(dir);
    fd = open((dir / ".run.lock").c_str(), O_RDWR | O_CREAT, 0644);
    REQUIRE(fd >= 0);
    REQUIRE(flock(fd, LOCK_EX | LOCK_NB) == 0);
    REQUIRE(ftruncate(fd, 0) == 0);
    REQUIRE(write(fd, holder.data(), holder.size()) == static_cast<ssize_t>(holder.size()));
  }
  ~HeldLock() { close(fd); }
};

/// The entries of `parent` whose names start with `prefix` (a replacement's leftovers).
std::size_t entries_starting(const fs::path& parent, const std::string& prefix) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(parent))
    n += e.path().filename().string().rfind(prefix, 0) == 0;
  return n;
}

/// Changes one byte in the middle of a file (of a parameter file: inside a weight matrix's data).
void flip_a_byte(const fs::path& f) {
  std::string bytes = file_bytes(f);
  bytes[bytes.size() / 2] ^= 0x5a;
  write_text(f, bytes);
}

/// Every file under `dir` with its bytes, to prove a failed command changed nothing.
std::vector<std::pair<std::string, std::string>> snapshot(const fs::path& dir) {
  std::vector<std::pair<std::string, std::string>> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files.emplace_back(e.path().string(), file_bytes(e.path()));
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

TEST_CASE("a bad stage-1 config file is exit code 2 naming the file and the key") {
  const fs::path dir = work("bc-config");
  const fs::path cfg = dir / "cfg.json";
  const std::string bc = "bc --preset smoke --out " + quoted(dir / "out") + " --config ";
  const std::string where = cfg.string();
  struct Case {
    std::string text;
    std::vector<std::string> parts;
  };
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  const Case cases[] = {
      {"{\"episodes\": 64,, }", {"malformed JSON at line 1, column 17", where}},
      {"{\"episodes\": 64, \"low_hidden\": [32,", {"truncated JSON", where}},
      {"", {"the file is empty", where}},
      {"{\"episodez\": 64}", {"unknown key \"episodez\"; did you mean \"episodes\"?", where}},
      {"{\"episodes\": \"many\"}",
       {"\"episodes\" must be an integer (int64), found a string", where}},
      {"{\"high_hidden\": 32}", {"\"high_hidden\" must be an array of integers", where}},
      {"{\"seed\": 1, \"seed\": 2}", {"duplicate key \"seed\"", where}},
      {"{\"batch_episodes\": -8}", {"\"batch_episodes\" is -8, but must be in [1, 65536]", where}},
      {"{\"latents\": 0}", {"\"latents\" is 0, but must be one of 10", where}},
      {"{\"high_depth\": 25}", {"high_depth is compile-time on corridor", "must be 24", where}},
      {"{\"high_depth\": 0}", {"\"high_depth\" is 0, but must be in [1, 1024]", where}},
      {"{\"dagger_rate\": 1.5}", {"\"dagger_rate\" is 1.5, but must be in [0, 1]", where}},
      {"{\"high_hidden\": [5000000]}", {"\"high_hidden[0]\" is 5000000", "[1, 65536]", where}},
      {"{\"replay_capacity\": 1e12}", {"\"replay_capacity\" is 1000000000000", where}},
      {"{\"warmup_episodes\": 500}", {"warmup_episodes must lie in [1, episodes]", where}},
      {"{\"episodes\": 1.5}",
       {"\"episodes\" must be an integer (int64), found a number 1.5", where}},
      {"{\"lr\": 1e999}", {"cannot read JSON: number overflow parsing '1e999'", where}},
      {"{\"seed\": " + deep + "}", {"nests deeper than 256 levels", where}},
  };
  for (const auto& c : cases) {
    write_text(cfg, c.text);
    expect_bad(bc + quoted(cfg), c.parts);
    CHECK(!fs::exists(dir / "out"));  // nothing written
  }
  // A config file that is missing, or is a folder.
  expect_bad(bc + quoted(dir / "none.json"), {"no such file", (dir / "none.json").string()});
  expect_bad(bc + quoted(dir), {"is a folder", dir.string()});
  // Overrides are as strict as a file and name themselves.
  expect_bad("bc --preset smoke --out " + quoted(dir / "out") + " --set lr",
             {"an override must look like key=value", "command line: lr"});
  expect_bad("bc --preset smoke --out " + quoted(dir / "out") + " --set latents=0",
             {"\"latents\" is 0", "command line: latents=0"});
  // Bytes that are not UTF-8 in an override's value are shown, not thrown.
  // (preset, the key this case used before, is the command line's since issue 33.)
  expect_bad("bc --preset smoke --out " + quoted(dir / "out") + " --set 'high_hidden=\xdb\xdb'",
             {"\"high_hidden\" must be an array of integers (int64), found a string "
              "\"\xef\xbf\xbd\xef\xbf\xbd\""});
  expect_bad("bc --preset smoke --out " + quoted(dir / "out") + " --set 'preset=\xdb\xdb'",
             {"the key \"preset\" is the command line's"});
  CHECK(!fs::exists(dir / "out"));
  fs::remove_all(dir);
}

TEST_CASE("a bad stage-2 config file is exit code 2 naming the file and the key") {
  const fs::path dir = work("transfer-config");
  const fs::path cfg = dir / "cfg.json";
  const std::string transfer =
      "transfer --method rec-sac --preset smoke --out " + quoted(dir / "out") + " --config ";
  const std::string where = cfg.string();
  struct Case {
    std::string text;
    std::vector<std::string> parts;
  };
  const Case cases[] = {
      {"{\"retrace_lambda\": 1.5}", {"\"retrace_lambda\" is 1.5, but must be in [0, 1]", where}},
      {"{\"retrace_lambda\": -0.1}", {"\"retrace_lambda\" is -0.1, but must be in [0, 1]", where}},
      {"{\"batch_episodes\": -1}", {"\"batch_episodes\" is -1", where}},
      {"{\"task\": \"semi-sparse-4\"}", {"task 'semi-sparse-4' is not --task 'sparse-2'", where}},
      // any task name is a valid config value (an environment of your own names its tasks);
      // the command's --task is the environment's and must agree
      {"{\"task\": \"sparse-3\"}", {"task 'sparse-3' is not --task 'sparse-2'", where}},
      {"{\"task\": \"\"}", {"\"task\" is \"\"", where}},
      {"{\"q_lrr\": 1e-4}", {"unknown key \"q_lrr\"; did you mean \"q_lr\"?", where}},
      {"[1, 2]", {"the config\" must be an object, found an array", where}},
      {"{\"eval_deterministic\": 1}", {"must be a boolean, found an integer 1", where}},
      {"{\"warmup_steps\": 1e9}", {"warmup_steps must lie in [0, env_steps)", where}},
  };
  for (const auto& c : cases) {
    write_text(cfg, c.text);
    expect_bad(transfer + quoted(cfg), c.parts);
    CHECK(!fs::exists(dir / "out"));
  }
  fs::remove_all(dir);
}

TEST_CASE("an unknown env, method or preset of apes bc and apes run is exit code 2") {
  const fs::path dir = work("names");
  const std::string out = " --out " + quoted(dir / "out");
  expect_bad("bc --env pendulum --preset smoke" + out, {"stage 1 runs on --env corridor"});
  expect_bad("bc --preset fast" + out, {"unknown stage 1 preset 'fast'", "valid presets"});
  expect_bad("run --method apes-h7 --preset smoke" + out,
             {"unknown method 'apes-h7'", "valid methods"});
  CHECK(!fs::exists(dir / "out"));
  fs::remove_all(dir);
}

TEST_CASE("a stage-1 run that is damaged, half written or of another env is exit code 2") {
  const std::string transfer = "transfer --method apes --preset smoke --out ";
  SECTION("a truncated parameter file") {
    const fs::path bc = bc_copy("truncated");
    const fs::path f = bc / "checkpoint" / "pi_l.params";
    const std::string bytes = file_bytes(f);
    write_text(f, bytes.substr(0, bytes.size() / 2));
    expect_bad(transfer + quoted(bc.parent_path() / "out") + " --from " + quoted(bc),
               {"not a valid parameter file", f.string()});
    CHECK(!fs::exists(bc.parent_path() / "out" / "result.json"));
  }
  SECTION("a parameter file of another version") {
    const fs::path bc = bc_copy("version");
    const fs::path f = bc / "checkpoint" / "pi_l.params";
    const std::string bytes = file_bytes(f);
    auto doc = nlohmann::json::from_cbor(bytes.begin(), bytes.end());
    doc["version"] = 2;
    const auto cbor = nlohmann::json::to_cbor(doc);
    write_text(f, std::string(cbor.begin(), cbor.end()));
    expect_bad(transfer + quoted(bc.parent_path() / "out") + " --from " + quoted(bc),
               {"unsupported parameter file version 2", f.string()});
  }
  SECTION("a corrupt parameter file") {
    const fs::path bc = bc_copy("corrupt");
    const fs::path f = bc / "checkpoint" / "pi_l.params";
    flip_a_byte(f);
    expect_bad(transfer + quoted(bc.parent_path() / "out") + " --from " + quoted(bc),
               {"data checksum mismatch (the file is corrupt)", f.string()});
  }
  SECTION("a parameter file of deeply nested CBOR (a stack overflow for a recursive reader)") {
    const fs::path bc = bc_copy("deep");
    const fs::path f = bc / "checkpoint" / "pi_l.params";
    write_text(f, std::string(1 << 20, '\x81') + '\x00');  // a million arrays of one element
    expect_bad(transfer + quoted(bc.parent_path() / "out") + " --from " + quoted(bc),
               {"nested deeper than 64 levels", f.string()});
  }
  SECTION("a parameter file that is a folder") {
    const fs::path bc = bc_copy("folder");
    const fs::path f = bc / "checkpoint" / "apes.params";  // the APES prior
    fs::remove(f);
    fs::create_directories(f);
    expect_bad(transfer + quoted(bc.parent_path() / "out") + " --from " + quoted(bc),
               {"cannot open the file for reading: it is a folder", f.string()});
  }
  SECTION("a missing parameter file of a half-written run") {
    const fs::path bc = bc_copy("missing");
    const fs::path f = bc / "checkpoint" / "apes.params";
    fs::remove(f);
    expect_bad(transfer + quoted(bc.parent_path() / "out") + " --from " + quoted(bc),
               {"cannot open the file for reading: no such file", f.string()});
  }
  SECTION("a run without result.json (stopped before it finished)") {
    const fs::path bc = bc_copy("unfinished");
    fs::remove(bc / "result.json");
    expect_bad(transfer + quoted(bc.parent_path() / "out") + " --from " + quoted(bc),
               {"is not a finished stage-1 run: result.json is missing", bc.string()});
  }
  SECTION("a run whose config.json does not match its checkpoint") {
    const fs::path bc = bc_copy("shape");
    auto cfg = apes::test::read_json(bc / "config.json");
    cfg["low_hidden"] = {48};
    write_text(bc / "config.json", cfg.dump(2));
    expect_bad(transfer + quoted(bc.parent_path() / "out") + " --from " + quoted(bc),
               {"has shape", "the model expects", (bc / "checkpoint").string()});
  }
  SECTION("a run with a malformed config.json") {
    const fs::path bc = bc_copy("config");
    write_text(bc / "config.json", "{\"episodes\": ");
    expect_bad(transfer + quoted(bc.parent_path() / "out") + " --from " + quoted(bc),
               {"truncated JSON", (bc / "config.json").string()});
  }
  SECTION("a run of another env") {
    const fs::path bc = bc_copy("env");
    auto result = apes::test::read_json(bc / "result.json");
    result["env"] = "pendulum";
    write_text(bc / "result.json", result.dump(2));
    expect_bad(transfer + quoted(bc.parent_path() / "out") + " --from " + quoted(bc),
               {"made on environment \"pendulum\", not corridor", (bc / "result.json").string()});
  }
}

TEST_CASE("an output folder that cannot be created is exit code 2 naming it") {
  const fs::path dir = work("out");
  write_text(dir / "file", "x");
  // Under a file, and a file itself.
  expect_bad("bc --preset smoke --out " + quoted(dir / "file" / "run"),
             {"Not a directory", (dir / "file" / "run").string()});
  expect_bad("transfer --method rec-sac --preset smoke --out " + quoted(dir / "file"),
             {"cannot create the run directory", (dir / "file").string()});
  // A folder the file system refuses (/proc takes no new entries, even from root).
  expect_bad("bc --preset smoke --out /proc/apes-bad-input", {"/proc/apes-bad-input"});
  CHECK(file_bytes(dir / "file") == "x");
  fs::remove_all(dir);
}

TEST_CASE("bad input leaves the files of an earlier good run untouched") {
  const fs::path bc = bc_copy("untouched");
  const auto before = snapshot(bc);
  const fs::path cfg = bc.parent_path() / "cfg.json";
  write_text(cfg, "{\"episodes\": -1}");
  expect_bad("bc --preset smoke --out " + quoted(bc) + " --config " + quoted(cfg),
             {"\"episodes\" is -1"});
  expect_bad("bc --preset smoke --out " + quoted(bc) + " --set high_hidden=[0]",
             {"\"high_hidden[0]\" is 0"});
  expect_bad("bc --env pendulum --preset smoke --out " + quoted(bc), {"corridor"});
  CHECK(snapshot(bc) == before);
}

// Issue 33, section 1: the output folder is the user's data.

TEST_CASE("apes bc and apes transfer refuse a folder that holds files apes did not make") {
  const fs::path dir = work("user-folder");
  fs::create_directories(dir / "state");
  write_text(dir / "notes.txt", "my notes");
  write_text(dir / "state" / "mine.txt", "mine");
  write_text(dir / "config.json", "{\"my\": \"settings\"}");
  const auto before = snapshot(dir);
  expect_bad("bc --preset smoke --out " + quoted(dir),
             {"holds no apes run", "choose another --out", dir.string()});
  expect_bad("bc --preset smoke --overwrite --out " + quoted(dir), {"holds no apes run"});
  expect_bad("transfer --method rec-sac --preset smoke --out " + quoted(dir),
             {"holds no apes run", dir.string()});
  CHECK(snapshot(dir) == before);
  CHECK(!fs::exists(dir / ".run.lock"));
  // An empty folder is fine.
  const fs::path empty = work("empty-folder");
  CHECK(cli("bc --preset smoke --out " + quoted(empty)).code == 0);
  CHECK(fs::exists(empty / "result.json"));
  fs::remove_all(dir);
  fs::remove_all(empty);
}

TEST_CASE("a finished run is replaced only with --overwrite, after the new run's first state") {
  const fs::path bc = bc_copy("overwrite");
  const auto before = snapshot(bc);
  expect_bad("bc --preset smoke --seed 5 --out " + quoted(bc),
             {"holds a finished stage-1 run", "--overwrite", bc.string()});
  expect_bad("bc --preset smoke --seed 5 --resume --overwrite --out " + quoted(bc),
             {"--resume and --overwrite exclude each other"});
  CHECK(snapshot(bc) == before);
  const auto r = cli("bc --preset smoke --seed 5 --overwrite --out " + quoted(bc));
  INFO(r.out);
  REQUIRE(r.code == 0);
  CHECK(apes::test::read_json(bc / "config.json").at("seed") == 5);
  CHECK(apes::test::read_json(bc / "result.json").at("seed") == 5);
  // Nothing left beside it: neither the replacement's folder nor the old run's.
  CHECK(entries_starting(bc.parent_path(), ".bc.") == 0);
}

TEST_CASE("a stage-1 run is never the output of a stage 2, nor a stage-2 run of a stage 1") {
  const fs::path bc = bc_copy("kinds");
  const auto before = snapshot(bc);
  const std::string transfer = "transfer --method apes --preset smoke --from " + quoted(bc);
  expect_bad(transfer + " --out " + quoted(bc),
             {"holds a stage-1 run (apes bc), and apes transfer never writes into it"});
  expect_bad(transfer + " --overwrite --out " + quoted(bc), {"never writes into it"});
  expect_bad("transfer --method rec-sac --preset smoke --out " + quoted(bc),
             {"holds a stage-1 run"});
  expect_bad(transfer + " --out " + quoted(bc / "checkpoint"),
             {"is inside " + bc.string(), "holds a stage-1 run"});
  expect_bad(transfer + " --out " + quoted(bc / "apes"), {"a run never writes into another run"});
  CHECK(snapshot(bc) == before);
  const fs::path tr = bc.parent_path() / "tr";
  REQUIRE(cli(transfer + " --out " + quoted(tr)).code == 0);
  const auto stage2 = snapshot(tr);
  expect_bad("bc --preset smoke --overwrite --out " + quoted(tr),
             {"holds a stage-2 run (apes transfer), and apes bc never writes into it"});
  CHECK(snapshot(tr) == stage2);
}

TEST_CASE("a run folder in use by another process is refused naming the holder") {
  const fs::path bc = bc_copy("locked");
  {
    const HeldLock lock(bc, "pid 4242: apes bc, since 2026-12-23 21:00:00");
    const auto before = snapshot(bc);
    const std::vector<std::string> holder{"another apes process is using this run folder",
                                          "pid 4242: apes bc, since 2026-12-23 21:00:00",
                                          bc.string()};
    expect_bad("bc --preset smoke --seed 4 --resume --out " + quoted(bc), holder);
    expect_bad("bc --preset smoke --seed 4 --overwrite --out " + quoted(bc), holder);
    expect_bad("transfer --method apes --preset smoke --from " + quoted(bc) + " --out " +
                   quoted(bc.parent_path() / "tr"),
               {"--from: an apes process is writing this stage-1 run", "pid 4242"});
    CHECK(!fs::exists(bc.parent_path() / "tr"));
    // A new folder that another process has just taken.
    const fs::path fresh = bc.parent_path() / "fresh";
    const HeldLock other(fresh, "pid 4343: apes bc, since 2026-12-23 21:00:01");
    expect_bad("bc --preset smoke --out " + quoted(fresh), {"pid 4343: apes bc"});
    CHECK(snapshot(bc) == before);
  }
  // Released, the same folder is usable again.
  CHECK(cli("bc --preset smoke --seed 4 --resume --out " + quoted(bc)).code == 0);
}

// Issue 33, section 2.

TEST_CASE("a key that the command line owns cannot be set with --set") {
  const fs::path dir = work("owned");
  const std::string out = " --out " + quoted(dir / "out");
  expect_bad("bc --preset smoke --set preset=paper" + out,
             {"the key \"preset\" is the command line's: give --preset instead", "preset=paper"});
  expect_bad("bc --preset smoke --set seed=3" + out, {"give --seed instead"});
  expect_bad("transfer --method rec-sac --preset smoke --set task=semi-sparse-4" + out,
             {"give --task instead"});
  expect_bad("transfer --method apes-h1 --preset smoke --set pretrained_high_level=true" + out,
             {"give --pretrained-high-level instead"});
  // Nor relabelled by a config file; "custom" marks values of one's own.
  const fs::path cfg = dir / "cfg.json";
  write_text(cfg, "{\"preset\": \"paper\"}");
  expect_bad("bc --preset smoke --config " + quoted(cfg) + out,
             {"the config's preset 'paper' is not --preset 'smoke'", cfg.string()});
  expect_bad("transfer --method rec-sac --preset smoke --config " + quoted(cfg) + out,
             {"is not --preset 'smoke'"});
  // A run's whole config.json keeps its own label (every value in it is the run's).
  const fs::path bc = bad_input_bc_run();
  CHECK(cli("bc --config " + quoted(bc / "config.json") + " --set episodes=40" + out).code == 0);
  CHECK(apes::test::read_json(dir / "out" / "config.json").at("preset") == "smoke");
  fs::remove_all(dir / "out");
  CHECK(!fs::exists(dir / "out"));
  fs::remove_all(dir);
}

TEST_CASE("apes transfer --from checks every file of the stage-1 run, naming the damaged one") {
  const std::string transfer = "transfer --method apes-h1 --preset smoke --out ";
  SECTION("a prior that the method does not load") {
    const fs::path bc = bc_copy("other-prior");
    const fs::path f = bc / "checkpoint" / "apes-s.params";
    flip_a_byte(f);
    expect_bad(transfer + quoted(bc.parent_path() / "out") + " --from " + quoted(bc),
               {"is damaged", "checksum does not match checksums.json", f.string()});
    CHECK(!fs::exists(bc.parent_path() / "out"));
  }
  SECTION("a file of the run that is missing") {
    const fs::path bc = bc_copy("no-attention");
    fs::remove(bc / "attention.json");
    expect_bad(transfer + quoted(bc.parent_path() / "out") + " --from " + quoted(bc),
               {"the file is missing", (bc / "attention.json").string()});
  }
  SECTION("a file that the run did not write") {
    const fs::path bc = bc_copy("extra");
    write_text(bc / "checkpoint" / "other.params", "x");
    expect_bad(transfer + quoted(bc.parent_path() / "out") + " --from " + quoted(bc),
               {"does not list", (bc / "checkpoint" / "other.params").string()});
  }
}

// Issue 33, section 3.

TEST_CASE("numbers out of range on the command line are refused as in config files") {
  const fs::path dir = work("numbers");
  const std::string out = " --out " + quoted(dir / "out");
  for (const char* seed : {"-1", "99999999999999999999", "1.5", "0x10", "''"}) {
    INFO(seed);
    for (const std::string cmd : {"bc --preset smoke", "transfer --method rec-sac --preset smoke",
                                  "run --preset smoke", "sac --steps 10"}) {
      const auto r = cli(cmd + " --seed " + seed + out);
      INFO(cmd << "\n" << r.out);
      CHECK(r.code == 2);
      CHECK(has(r.out, "is not a whole number in [0, 18446744073709551615]"));
    }
    CHECK(cli(std::string("expert --episodes 3 --seed ") + seed).code == 2);
  }
  CHECK(cli("expert --episodes -1").code == 2);
  CHECK(cli("sac --steps 10 --eval-every -1" + out).code == 2);
  CHECK(!fs::exists(dir / "out"));
  // The largest seed is a seed.
  CHECK(cli("expert --episodes 1 --seed 18446744073709551615").code == 0);
  fs::remove_all(dir);
}

TEST_CASE("sizes that cannot be allocated are refused before allocating, naming the key") {
  const fs::path dir = work("sizes");
  const std::string out = " --out " + quoted(dir / "out");
  const fs::path deep = dir / "layers.json";
  std::string layers = "{\"high_hidden\": [1";
  for (int i = 1; i < 1000000; ++i) layers += ",1";
  write_text(deep, layers + "]}");
  expect_bad("bc --preset smoke --config " + quoted(deep) + out,
             {"\"high_hidden\" has 1000000 layers, but may have at most 16", deep.string()});
  expect_bad("bc --preset smoke --set prior_hidden=[65536,65536]" + out,
             {"\"prior_hidden\" asks for about", "parameters in one network"});
  expect_bad("transfer --method rec-sac --preset smoke --set critic_hidden=[40000,40000]" + out,
             {"\"critic_hidden\" asks for about", "parameters"});
  expect_bad("bc --preset smoke --set batch_episodes=6000 --set low_hidden=[4096,4096]" + out,
             {"\"low_hidden\" with \"batch_episodes\" 6000", "activations in one update"});
  CHECK(!fs::exists(dir / "out"));
  fs::remove_all(dir);
}

TEST_CASE("a learning rate of 0 is refused, a frozen mask or temperature is warned about") {
  const fs::path dir = work("rates");
  const std::string out = " --out " + quoted(dir / "out");
  expect_bad("bc --preset smoke --set lr=0" + out, {"\"lr\" is 0, but must be > 0"});
  for (const char* key : {"q_lr", "pi_lr", "tau"})
    expect_bad(std::string("transfer --method rec-sac --preset smoke --set ") + key + "=0" + out,
               {std::string("\"") + key + "\" is 0, but must be > 0"});
  CHECK(!fs::exists(dir / "out"));
  const auto r = cli("bc --preset smoke --set mask_lr=0" + out);
  CHECK(r.code == 0);
  CHECK(has(r.out, "warning: mask_lr is 0: the attention mask never learns"));
  fs::remove_all(dir);
}
#endif
