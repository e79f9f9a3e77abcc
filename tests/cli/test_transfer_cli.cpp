// `apes run` and `apes transfer` on the smoke preset: the files they write and their answers to
// bad input (exit code 2, a message naming the problem, nothing written).
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "../support/run_cli.hpp"
#include "apes/methods/trained.hpp"
#include "apes/paper/corridor.hpp"

#ifdef APES_CLI
namespace {
using apes::test::cli;
using apes::test::has;
using apes::test::read_json;
using apes::test::scratch;

/// One smoke stage-1 run shared by the tests below.
const std::filesystem::path& transfer_bc_run() {
  static const std::filesystem::path dir = [] {
    // ctest runs each test case in its own process, at the same time: one directory per process.
    auto d = scratch("transfer-bc-" + std::to_string(getpid()));
    const auto r = cli("bc --preset smoke --seed 2 --out '" + d.string() + "'");
    REQUIRE(r.code == 0);
    return d;
  }();
  return dir;
}
}  // namespace

TEST_CASE("apes run does both stages and prints APES beside a baseline and the paper") {
  const auto dir = scratch("run-smoke");
  const auto r =
      cli("run --task sparse-2 --method apes --method rec-sac --preset smoke --seed 1 "
          "--out '" +
          dir.string() + "'");
  INFO(r.out);
  REQUIRE(r.code == 0);
  CHECK(has(r.out, "paper (7 seeds)"));
  CHECK(has(r.out, "0.92"));  // APES's sparse-2 number in Table 2
  CHECK(std::filesystem::exists(dir / "bc" / "checkpoint" / "pi_l.params"));
  for (const char* m : {"apes", "rec-sac"}) {
    const auto res = read_json(dir / m / "result.json");
    for (const char* key : {"method", "env", "task", "seed", "preset", "env_steps", "wall_seconds",
                            "return_mean", "return_std", "curve", "eval_episodes"})
      CHECK(res.contains(key));
    CHECK(res.at("method") == m);
    CHECK(res.at("seed") == 1);
    CHECK(res.at("env_steps").get<int>() >= 600);
    CHECK(!res.at("curve").empty());
    CHECK(res.at("curve")[0].size() == 2);
    std::ifstream csv(dir / m / "metrics.csv");
    std::string header, line;
    std::getline(csv, header);
    CHECK(has(header, "env_steps,updates"));
    int rows = 0;
    while (std::getline(csv, line)) ++rows;
    CHECK(rows >= 6);  // log_every 100 over 600 steps
    CHECK(std::filesystem::exists(dir / m / "config.json"));
    CHECK(std::filesystem::exists(dir / m / "checkpoint" / "critic.params"));
  }
  CHECK(std::filesystem::exists(dir / "apes" / "checkpoint" / "pi_h.params"));
  CHECK(std::filesystem::exists(dir / "rec-sac" / "checkpoint" / "pi.params"));
  // A second run reuses the finished stage 1 and reproduces the same numbers.
  const auto r2 =
      cli("run --task sparse-2 --method apes --preset smoke --seed 1 --out '" + dir.string() + "'");
  REQUIRE(r2.code == 0);
  CHECK(has(r2.out, "reusing the finished run"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("apes transfer gives a bit-identical result.json for a seed and another for another") {
  const auto a = scratch("transfer-a"), b = scratch("transfer-b"), c = scratch("transfer-c");
  const std::string args =
      "transfer --task semi-sparse-4 --method apes-h1 --preset smoke --from '" +
      transfer_bc_run().string() + "' --out ";
  REQUIRE(cli(args + "'" + a.string() + "' --seed 3").code == 0);
  REQUIRE(cli(args + "'" + b.string() + "' --seed 3").code == 0);
  REQUIRE(cli(args + "'" + c.string() + "' --seed 4").code == 0);
  auto ra = read_json(a / "result.json"), rb = read_json(b / "result.json"),
       rc = read_json(c / "result.json");
  // Everything but the wall-clock time, bit for bit (JSON keeps every double exactly).
  CHECK(apes::test::without_wall_clock(ra) == apes::test::without_wall_clock(rb));
  CHECK(apes::test::metrics_without_seconds(a / "metrics.csv") ==
        apes::test::metrics_without_seconds(b / "metrics.csv"));
  CHECK(apes::test::metrics_without_seconds(a / "metrics.csv") !=
        apes::test::metrics_without_seconds(c / "metrics.csv"));
  for (const auto& d : {a, b, c}) std::filesystem::remove_all(d);
}

TEST_CASE("apes transfer answers bad input with exit code 2 and writes nothing") {
  const auto dir = scratch("transfer-bad");
  const std::string out = " --out '" + dir.string() + "'";
  const std::string from = " --from '" + transfer_bc_run().string() + "'";
  struct Case {
    std::string args, message;
  };
  const Case cases[] = {
      {"transfer --method apes-h7 --preset smoke" + from, "valid methods"},
      {"transfer --method apes --preset smoke", "--from"},
      {"transfer --method apes --preset smoke --from /nonexistent/bc", "no such stage-1 run"},
      {"transfer --method apes --preset smoke --from /tmp", "is not a finished stage-1 run"},
      {"transfer --task sparse-3 --method apes --preset smoke" + from, "valid tasks"},
      {"transfer --env pendulum --method rec-sac --preset smoke", "corridor"},
      {"transfer --method apes --preset smoke --set q_lrr=1" + from, "q_lrr"},
      {"transfer --method apes --preset smoke --set retrace_lambda=2" + from, "retrace_lambda"},
      {"transfer --method apes --preset fast" + from, "valid presets"},
      {"transfer --method rec-sac --preset smoke --pretrained-high-level" + from, "flat policy"},
      {"transfer --method hier-rec-sac --preset smoke --pretrained-high-level", "--from"},
  };
  for (const auto& c : cases) {
    const auto r = cli(c.args + out);
    INFO(c.args << "\n" << r.out);
    CHECK(r.code == 2);
    CHECK(has(r.out, c.message));
    CHECK(!std::filesystem::exists(dir / "result.json"));
  }
  // A method without a prior needs no stage-1 run.
  const auto r = cli("transfer --method rec-sac --preset smoke" + out);
  CHECK(r.code == 0);
  std::filesystem::remove_all(dir);
}

TEST_CASE(
    "corridor's reading of \"0, otherwise\" is recorded by both stages and changes training") {
  // The default is the literal reading, `hallway`; a run of it records its settings. `stay` (our
  // former reading, the settings of every run made before they were recorded) records none.
  const auto bc = scratch("literal-bc"), t1 = scratch("literal-t1"), t0 = scratch("literal-t0");
  REQUIRE(
      cli("bc --preset smoke --seed 2 --env-set otherwise=stay --out '" + bc.string() + "'").code ==
      0);
  CHECK(!std::filesystem::exists(bc / "env.json"));
  CHECK(!read_json(bc / "result.json").contains("env_settings"));
  const nlohmann::json recorded = {{"w", 0.9}, {"otherwise", "hallway"}};
  CHECK(read_json(transfer_bc_run() / "env.json") == recorded);
  CHECK(read_json(transfer_bc_run() / "result.json").at("env_settings") == recorded);
  const std::string args =
      "transfer --task sparse-2 --method apes-h1 --preset smoke --seed 3 --from '" +
      transfer_bc_run().string() + "' --out ";
  REQUIRE(cli(args + "'" + t1.string() + "'").code == 0);
  REQUIRE(cli(args + "'" + t0.string() + "' --env-set otherwise=stay").code == 0);
  CHECK(read_json(t1 / "run.json").at("env_settings") == recorded);
  CHECK(!read_json(t0 / "run.json").contains("env_settings"));
  // The same seed on the two readings: the episodes differ.
  CHECK(apes::test::metrics_without_seconds(t1 / "metrics.csv") !=
        apes::test::metrics_without_seconds(t0 / "metrics.csv"));
  // --resume with the other reading is refused, in both stages and both ways.
  const auto r1 = cli(args + "'" + t1.string() + "' --resume --env-set otherwise=stay");
  INFO(r1.out);
  CHECK(r1.code == 2);
  CHECK(has(r1.out, "differs from this command's at key 'env_settings'"));
  const auto r0 = cli(args + "'" + t0.string() + "' --resume");
  CHECK(r0.code == 2);
  CHECK(has(r0.out, "records no env_settings, so the run was made with --env-set otherwise=stay"));
  CHECK(cli(args + "'" + t0.string() + "' --resume --env-set otherwise=stay").code == 0);
  // A stage-1 run of other settings than this run's defaults: refused without --env-set, naming
  // both and writing nothing; with --env-set it is the user's choice, said on stderr.
  const auto mix = scratch("literal-mix");
  const std::string from_stay =
      "transfer --task sparse-2 --method apes-h1 --preset smoke --seed 3 --from '" + bc.string() +
      "' --out '" + mix.string() + "'";
  const auto m0 = cli(from_stay);
  INFO(m0.out);
  CHECK(m0.code == 2);
  CHECK(has(m0.out, "the stage-1 run was made with --env-set otherwise=stay"));
  CHECK(has(m0.out, "give --env-set to choose"));
  CHECK(!std::filesystem::exists(mix / "run.json"));
  const auto m1 = cli(from_stay + " --env-set otherwise=hallway");
  CHECK(m1.code == 0);
  CHECK(has(m1.out, "note: the stage-1 run"));
  CHECK(cli(from_stay + " --overwrite --env-set otherwise=stay").code == 0);
  const auto b0 = cli("bc --preset smoke --seed 2 --resume --out '" + bc.string() + "'");
  CHECK(b0.code == 2);
  CHECK(has(b0.out, "has no env.json, so it was made with --env-set otherwise=stay"));
  const auto b1 = cli("bc --preset smoke --seed 2 --resume --env-set otherwise=stay --out '" +
                      transfer_bc_run().string() + "'");
  CHECK(b1.code == 2);
  CHECK(has(b1.out, "env.json differs"));
  CHECK(read_json(transfer_bc_run() / "env.json") == recorded);
  // Bad values name the setting; nothing is written.
  const auto bad = scratch("literal-bad");
  for (const auto& [item, message] : std::vector<std::pair<std::string, std::string>>{
           {"otherwise=back", "otherwise is 'hallway'"},
           {"w=0", "w is the bins' width"},
           {"w=abc", "w is the bins' width"},
           {"width=0.5", "corridor has no setting 'width'; valid settings: w, otherwise"}}) {
    const auto b = cli(args + "'" + bad.string() + "' --env-set " + item);
    INFO(item << ": " << b.out);
    CHECK(b.code == 2);
    CHECK(has(b.out, message));
    CHECK(!std::filesystem::exists(bad / "run.json"));
  }
  for (const auto& d : {bc, t1, t0, bad, mix}) std::filesystem::remove_all(d);
}

TEST_CASE("apes run refuses a stage 1 of another seed or preset, and --overwrite replaces it") {
  const auto dir = scratch("run-options");
  const std::string run = "run --method rec-sac --out '" + dir.string() + "'";
  REQUIRE(cli(run + " --preset smoke --seed 1").code == 0);
  const std::string bc_result = apes::test::file_bytes(dir / "bc" / "result.json");
  auto r = cli(run + " --preset smoke --seed 2");
  INFO(r.out);
  CHECK(r.code == 2);
  CHECK(has(r.out, "the stage-1 run there was made with --seed 1, not --seed 2"));
  r = cli(run + " --preset quick --seed 1");
  CHECK(r.code == 2);
  CHECK(has(r.out, "made with --preset smoke, not --preset quick"));
  CHECK(apes::test::file_bytes(dir / "bc" / "result.json") == bc_result);
  // Another stage-2 option on the finished stage 2: the key named, and how to replace it.
  r = cli(run + " --preset smoke --seed 1 --task semi-sparse-4");
  INFO(r.out);
  CHECK(r.code == 2);
  CHECK(has(r.out, "rec-sac/config.json differs from this command's at key"));
  CHECK(has(r.out, "apes run: use another --out, or --overwrite to replace the run"));
  // The same options: both stages reused.
  r = cli(run + " --preset smoke --seed 1");
  CHECK(r.code == 0);
  CHECK(has(r.out, "reusing the finished run"));
  CHECK(has(r.out, "is finished"));
  r = cli(run + " --preset smoke --seed 2 --overwrite");
  CHECK(r.code == 0);
  CHECK(read_json(dir / "bc" / "config.json").at("seed") == 2);
  CHECK(read_json(dir / "rec-sac" / "result.json").at("seed") == 2);
  std::filesystem::remove_all(dir);
}
TEST_CASE("methods::load_policy reads a finished run back: its final evaluation is the run's") {
  // The three shapes of pi: a frozen reused pi^L (apes, with a prior), a new pi^H and pi^L
  // (apes-h1-kl-a) and a flat pi (rec-sac).
  using C = apes::CorridorMaze<>;
  namespace fs = std::filesystem;
  const auto dir = scratch("load-policy");
  const auto load = [](const apes::methods::Stage2Run& run) {
    return apes::methods::load_policy<C, apes::paper::kCorridorDepth>(run, "corridor");
  };
  for (const char* m : {"apes", "apes-h1-kl-a", "rec-sac"}) {
    const auto r = cli(std::string("transfer --task semi-sparse-4 --method ") + m +
                       " --preset smoke --seed 3 --from '" + transfer_bc_run().string() +
                       "' --out '" + (dir / m).string() + "'");
    INFO(r.out);
    REQUIRE(r.code == 0);
    const auto run = apes::methods::Stage2Run::read(dir / m, "corridor");
    CHECK(run.method == m);
    CHECK(run.needs_stage1 == (std::string(m) != "rec-sac"));  // apes-h1-kl-a: its prior
    auto pi = load(run);
    const auto result = read_json(dir / m / "result.json");
    const apes::ReturnStats s = pi->final_evaluation();
    CHECK(s.mean() == result.at("return_mean").get<double>());
    CHECK(s.stddev() == result.at("return_std").get<double>());
    CHECK(s.episodes() == result.at("eval_episodes").get<std::size_t>());
    CHECK(pi->env_steps() == result.at("env_steps").get<std::int64_t>());
    // From the run's last training state (what an unfinished run has): at the end of training,
    // the same modules, so the same final evaluation; the state's own env steps.
    const auto state =
        apes::io::Checkpoint::open(dir / m / "state", {"apes.stage2-state", 1, "corridor"});
    const auto from_state = apes::methods::load_policy<C, apes::paper::kCorridorDepth>(
        run, "corridor", C(), apes::methods::Stage2Run::kWhereNow, &state);
    CHECK(from_state->env_steps() == result.at("env_steps").get<std::int64_t>());
    CHECK(from_state->final_evaluation().mean() == s.mean());
    // It acts in a loop of one's own as it evaluates: the same episode for the same stream.
    apes::data::Episode<C> ep;
    apes::Rng a(7), b(7);
    C env = pi->begin_episode(ep, a);
    const auto first = pi->action(ep, true, a);
    C env2 = pi->begin_episode(ep, b);
    CHECK(pi->action(ep, true, b) == first);
    (void)env;
    (void)env2;
  }
  // Not a stage-2 run, another environment, a stage-1 run that moved or changed: refused by name.
  CHECK_THROWS_WITH(apes::methods::Stage2Run::read(transfer_bc_run(), "corridor"),
                    Catch::Contains("is not a stage-2 run: run.json is missing"));
  CHECK_THROWS_WITH(apes::methods::Stage2Run::read(dir / "apes", "stack"),
                    Catch::Contains("made on environment corridor, not stack"));
  const auto moved = dir / "moved-bc";
  fs::copy(transfer_bc_run(), moved, fs::copy_options::recursive);
  const auto elsewhere = apes::methods::Stage2Run::read(dir / "apes", "corridor", moved);
  CHECK(elsewhere.from == moved);
  CHECK(load(elsewhere)->final_evaluation().mean() ==
        read_json(dir / "apes" / "result.json").at("return_mean").get<double>());
  std::ofstream(moved / "checkpoint" / "pi_l.params", std::ios::binary) << "other modules";
  CHECK_THROWS_WITH(load(elsewhere), Catch::Contains("run.json's from_checkpoint"));
  // Final modules without result.json: the run has not finished.
  const auto unfinished = dir / "unfinished";
  fs::copy(dir / "rec-sac", unfinished, fs::copy_options::recursive);
  fs::remove(unfinished / "result.json");
  CHECK_THROWS_WITH(load(apes::methods::Stage2Run::read(unfinished, "corridor")),
                    Catch::Contains("result.json is missing: the run has not finished"));
  // A sweep's layout: run.json names its stage-1 run relative to the sweep's folder, which is
  // found above the run wherever the folder is now.
  const auto sweep = dir / "moved-sweep";
  fs::create_directories(sweep / "runs");
  fs::copy(transfer_bc_run(), sweep / "bc", fs::copy_options::recursive);
  fs::copy(dir / "apes", sweep / "runs" / "apes", fs::copy_options::recursive);
  auto info = read_json(sweep / "runs" / "apes" / "run.json");
  info["from"] = "bc";
  std::ofstream(sweep / "runs" / "apes" / "run.json") << info.dump();
  const auto in_sweep = apes::methods::Stage2Run::read(sweep / "runs" / "apes", "corridor");
  CHECK(in_sweep.from == fs::absolute(sweep) / "bc");
  CHECK(load(in_sweep)->final_evaluation().mean() ==
        read_json(dir / "apes" / "result.json").at("return_mean").get<double>());
  const auto nowhere = apes::methods::Stage2Run::read(dir / "apes", "corridor", dir / "none");
  CHECK_THROWS_WITH(load(nowhere), Catch::Contains("is not there"));
  fs::remove_all(dir);
}

#endif
