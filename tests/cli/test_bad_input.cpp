// Bad input to the `apes` command (docs/robustness.md, issue 9 section 2): every case exits with
// code 2 and one line naming the problem and the place (the file, the key, the folder), never
// crashes, and leaves the files of an earlier good run as they were. Cases already covered by
// test_cli.cpp and test_transfer_cli.cpp (unknown env, task, method and preset of `apes expert`
// and `apes transfer`, --set retrace_lambda=2, a --from folder that does not exist or is not a
// stage-1 run) are not repeated here.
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
      {"{\"high_depth\": 25}", {"\"high_depth\" is 25, but must be one of 24", where}},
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
  expect_bad("bc --preset smoke --out " + quoted(dir / "out") + " --set 'preset=\xdb\xdb'",
             {"\"preset\" is \"\xef\xbf\xbd\xef\xbf\xbd\", but must be one of"});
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
      {"{\"task\": \"sparse-3\"}", {"\"task\" is \"sparse-3\"", where}},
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
    std::string bytes = file_bytes(f);
    bytes[bytes.size() / 2] ^= 0x5a;  // inside a weight matrix's data
    write_text(f, bytes);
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
#endif
