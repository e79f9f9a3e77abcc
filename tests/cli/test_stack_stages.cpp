// `apes bc`, `apes transfer`, `apes run` and `apes sweep` on the Bullet Stack domain (issue 6,
// section 6) on the smoke preset: the files they write, determinism by seed, a resumed run that
// ends bit-identical to an uninterrupted one, and the refusal of a stage-1 run of another env.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "../support/run_cli.hpp"

#if defined(APES_CLI) && defined(APES_CLI_WITH_STACK)
namespace {
using apes::test::cli;
namespace fs = std::filesystem;
using apes::test::check_same_files;
using apes::test::file_bytes;
using apes::test::has;
using apes::test::metrics_without_seconds;
using apes::test::quoted;
using apes::test::read_json;
using apes::test::without_wall_clock;

/// One scratch directory per process and name (ctest runs test cases in parallel processes).
fs::path stack_stages_scratch(const std::string& name) {
  return apes::test::scratch("stack-stages-" + name + "-" + std::to_string(getpid()));
}

const std::string kBc = "bc --env stack --preset smoke --seed 2 --out ";
const std::string kTransfer = "transfer --env stack --task blocks-4 --preset smoke ";

/// One smoke stage-1 run on Stack shared by the test cases of this process.
const fs::path& stack_stages_bc_run() {
  static const fs::path dir = [] {
    auto d = stack_stages_scratch("bc");
    const auto r = cli(kBc + quoted(d));
    INFO(r.out);
    REQUIRE(r.code == 0);
    return d;
  }();
  return dir;
}
}  // namespace

TEST_CASE("apes bc --env stack writes a stage-1 run of depth 5 with every prior") {
  const auto r = read_json(stack_stages_bc_run() / "result.json");
  CHECK(r.at("env") == "stack");
  CHECK(r.at("preset") == "smoke");
  CHECK(r.at("seed") == 2);
  for (const char* p : {"apes", "apes-h20", "apes-h10", "apes-h1", "apes-s"}) {
    INFO(p);
    REQUIRE(r.at("priors").contains(p));
    CHECK(r["priors"][p].at("kl").get<double>() >= 0);
    CHECK(fs::exists(stack_stages_bc_run() / "checkpoint" / (std::string(p) + ".params")));
  }
  CHECK(r.at("expert_return_mean").get<double>() > 1.0);  // the expert stacks the source pairs
  CHECK(r.at("episodes") == 40);
  // The clone on each source task, and how its episodes failed (Stack classifies failures):
  // every episode either succeeded or has one cause.
  REQUIRE(r.at("source_tasks").size() == 6);
  for (const auto& t : r.at("source_tasks")) {
    INFO(t.dump());
    std::int64_t failed = 0;
    for (const auto& [cause, count] : t.at("policy_failures").items()) {
      CHECK(cause != "none");
      failed += count.get<std::int64_t>();
    }
    CHECK(failed + std::llround(t.at("policy_success_rate").get<double>()) == 1);  // 1 episode
  }
  // The settings that made the demonstrations, so runs made with another expert noise differ.
  // (0.1: StackConfig's default, docs/stack.md; this test binary does not link Bullet.)
  CHECK(r.at("env_settings").at("expert_noise").get<double>() == 0.1);
  CHECK(r.at("env_settings").at("block_masses").size() == 4);
  CHECK(read_json(stack_stages_bc_run() / "env.json") == r.at("env_settings"));
  const auto cfg = read_json(stack_stages_bc_run() / "config.json");
  CHECK(cfg.at("high_depth") == 5);  // appendix D: pi^H's history depth on Stack
  CHECK(cfg.at("episodes") == 40);
  CHECK(fs::exists(stack_stages_bc_run() / "checkpoint" / "pi_l.params"));
  CHECK(fs::exists(stack_stages_bc_run() / "attention.json"));
  // The same seed again: the same result.json, bit for bit but the wall-clock time.
  const auto again = stack_stages_scratch("bc-again");
  REQUIRE(cli(kBc + quoted(again)).code == 0);
  CHECK(without_wall_clock(read_json(again / "result.json")) == without_wall_clock(r));
  CHECK(file_bytes(again / "attention.json") ==
        file_bytes(stack_stages_bc_run() / "attention.json"));
  fs::remove_all(again);
}

TEST_CASE(
    "apes bc/transfer --env-set: the environment's settings reach training and are recorded") {
  // The paper's expert noise: other demonstrations, so another clone, and the run says so.
  const auto noisy = stack_stages_scratch("bc-noise");
  const auto r = cli(kBc + quoted(noisy) + " --env-set expert_noise=0.2 --env-set substeps=15");
  INFO(r.out);
  REQUIRE(r.code == 0);
  const auto res = read_json(noisy / "result.json");
  CHECK(res.at("env_settings").at("expert_noise").get<double>() == 0.2);
  CHECK(read_json(noisy / "env.json") == res.at("env_settings"));
  const auto plain = read_json(stack_stages_bc_run() / "result.json");
  CHECK(res.at("priors") != plain.at("priors"));
  // --resume with other settings is refused, with the run left as it was.
  const auto before = file_bytes(noisy / "result.json");
  const auto again = cli(kBc + quoted(noisy) + " --resume");
  CHECK(again.code == 2);
  CHECK(has(again.out, "env.json"));
  CHECK(file_bytes(noisy / "result.json") == before);
  // Stage 2 takes them too (recorded in run.json only when given).
  const auto t = stack_stages_scratch("transfer-friction");
  const auto tr =
      cli(kTransfer + "--method rec-sac --seed 1 --env-set friction=0.8 --out " + quoted(t));
  INFO(tr.out);
  REQUIRE(tr.code == 0);
  CHECK(read_json(t / "run.json").at("env_settings").at("friction").get<double>() == 0.8);
  // apes render --policy draws the run's trained policy from its training state, the same
  // episode for the same seed; what is not a stage-2 run of stack is refused.
  const auto pics = stack_stages_scratch("render-policy");
  for (const char* sub : {"a", "b"}) {
    const auto p = cli("render --env stack --width 64 --height 48 --seed 3 --policy " + quoted(t) +
                       " --out " + quoted(pics / sub));
    INFO(p.out);
    REQUIRE(p.code == 0);
    CHECK(fs::exists(pics / sub / "frame-00-start.png"));
  }
  const auto traj = read_json(pics / "a" / "trajectory.json");
  CHECK(traj.at("policy").at("method") == "rec-sac");
  CHECK(traj.at("task") == "blocks-4");
  CHECK(traj.at("steps").size() >= 2);
  CHECK(traj == read_json(pics / "b" / "trajectory.json"));
  CHECK(traj.at("policy").at("modules") == "checkpoint");
  CHECK(traj.at("policy").at("env_steps") == read_json(t / "result.json").at("env_steps"));
  // A run that has not finished (no result.json) is drawn from its last training state: at the
  // end of training, the same policy as the final modules, so the same episode.
  const auto unfinished = stack_stages_scratch("render-unfinished");
  fs::copy(t, unfinished, fs::copy_options::recursive);
  fs::remove(unfinished / "result.json");
  const auto u = cli("render --env stack --width 64 --height 48 --seed 3 --policy " +
                     quoted(unfinished) + " --out " + quoted(pics / "u"));
  INFO(u.out);
  REQUIRE(u.code == 0);
  auto from_state = read_json(pics / "u" / "trajectory.json");
  CHECK(from_state.at("policy").at("modules") == "state");
  CHECK(from_state.at("policy").at("env_steps") == traj.at("policy").at("env_steps"));
  from_state.erase("policy");
  auto from_checkpoint = traj;
  from_checkpoint.erase("policy");
  CHECK(from_state == from_checkpoint);
  // Neither final modules nor a training state: refused by name.
  fs::remove_all(unfinished / "state");
  const auto neither =
      cli("render --env stack --policy " + quoted(unfinished) + " --out " + quoted(pics / "c"));
  CHECK(neither.code == 2);
  CHECK(has(neither.out, "nor a training state"));
  fs::remove_all(unfinished);
  const auto not_stage2 = cli("render --env stack --policy " + quoted(stack_stages_bc_run()) +
                              " --out " + quoted(pics / "c"));
  CHECK(not_stage2.code == 2);
  CHECK(has(not_stage2.out, "--policy"));
  const auto other_task = cli("render --env stack --task source-0-1 --policy " + quoted(t) +
                              " --out " + quoted(pics / "c"));
  CHECK(other_task.code == 2);
  CHECK(has(other_task.out, "leave out --task"));
  const auto needless_from = cli("render --env stack --policy " + quoted(t) + " --from " +
                                 quoted(stack_stages_bc_run()) + " --out " + quoted(pics / "c"));
  CHECK(needless_from.code == 2);
  CHECK(has(needless_from.out, "reuses no stage-1 modules"));
  fs::remove_all(pics);
  // Bad settings: a usage error naming the problem, and nothing written.
  const auto bad = stack_stages_scratch("bc-bad");
  for (const std::string& item :
       {std::string("tube=3"), std::string("expert_noise=-1"), std::string("substeps=2.5"),
        std::string("friction=abc"), std::string("expert_noise")}) {
    const auto b = cli(kBc + quoted(bad) + " --env-set " + item);
    INFO(item << ": " << b.out);
    CHECK(b.code == 2);
    CHECK(has(b.out, "--env-set"));
    CHECK(!fs::exists(bad / "config.json"));
  }
  CHECK(has(cli(kBc + quoted(bad) + " --env-set tube=3").out, "valid settings: expert_noise"));
  const auto corridor =
      cli("bc --env corridor --preset smoke --out " + quoted(bad) + " --env-set expert_noise=0.2");
  CHECK(corridor.code == 2);
  CHECK(has(corridor.out, "corridor has no setting 'expert_noise'; valid settings: w, otherwise"));
  CHECK(!fs::exists(bad / "config.json"));
  fs::remove_all(noisy);
  fs::remove_all(t);
  fs::remove_all(bad);
}

TEST_CASE("apes run --env stack does both stages on blocks-4 beside the paper's Stack column") {
  const auto dir = stack_stages_scratch("run");
  const auto r =
      cli("run --env stack --method apes --method rec-sac --preset smoke --seed 1 --out " +
          quoted(dir) + " --env-set expert_noise=0.05");
  INFO(r.out);
  REQUIRE(r.code == 0);
  CHECK(has(r.out, "APES end to end on stack blocks-4"));
  CHECK(has(r.out, "3.36"));  // APES's blocks-4 number in Table 2
  for (const char* m : {"apes", "rec-sac"}) {
    INFO(m);
    const auto res = read_json(dir / m / "result.json");
    CHECK(res.at("method") == m);
    CHECK(res.at("env") == "stack");
    CHECK(res.at("task") == "blocks-4");
    CHECK(res.at("seed") == 1);
    CHECK(res.at("env_steps").get<int>() >= 600);
    CHECK(res.at("eval_episodes") == 5);
    CHECK(!res.at("curve").empty());
    CHECK(res.at("return_mean").get<double>() >= 0);
    CHECK(res.at("return_mean").get<double>() <= 4);
    CHECK(read_json(dir / m / "run.json").at("env") == "stack");
    CHECK(read_json(dir / m / "config.json").at("task") == "blocks-4");
  }
  CHECK(read_json(dir / "apes" / "result.json").at("paper").at("mean") == 3.36);
  CHECK(read_json(dir / "rec-sac" / "result.json").at("paper").at("mean") == 0.01);
  CHECK(read_json(dir / "bc" / "result.json").at("env") == "stack");
  // --env-set reaches both stages, and each records it.
  CHECK(read_json(dir / "bc" / "env.json").at("expert_noise").get<double>() == 0.05);
  for (const char* m : {"apes", "rec-sac"})
    CHECK(read_json(dir / m / "run.json").at("env_settings").at("expert_noise").get<double>() ==
          0.05);
  // APES's policy drawn from the run (its stage-1 modules from run.json's from, or from --from,
  // which must hold the checkpoint it was trained from).
  const auto pic = cli("render --env stack --width 32 --height 24 --policy " +
                       quoted(dir / "apes") + " --out " + quoted(dir / "pic"));
  INFO(pic.out);
  CHECK(pic.code == 0);
  CHECK(read_json(dir / "pic" / "trajectory.json").at("expert_noise").get<double>() == 0.05);
  fs::rename(dir / "bc", dir / "bc-moved");
  const auto lost = cli("render --env stack --width 32 --height 24 --policy " +
                        quoted(dir / "apes") + " --out " + quoted(dir / "pic2"));
  CHECK(lost.code == 2);
  CHECK(has(lost.out, "is not there; give where it is now with --from BCDIR"));
  CHECK(!fs::exists(dir / "pic2" / "trajectory.json"));
  const auto moved =
      cli("render --env stack --width 32 --height 24 --policy " + quoted(dir / "apes") +
          " --from " + quoted(dir / "bc-moved") + " --out " + quoted(dir / "pic2"));
  CHECK(moved.code == 0);
  fs::rename(dir / "bc-moved", dir / "bc");
  const auto wrong_from = cli("render --env stack --policy " + quoted(dir / "apes") + " --from " +
                              quoted(stack_stages_bc_run()) + " --out " + quoted(dir / "pic3"));
  CHECK(wrong_from.code == 2);
  CHECK(has(wrong_from.out, "from_checkpoint"));
  // Run again with other settings: refused, naming the file, the runs as they were.
  const auto again =
      cli("run --env stack --method apes --preset smoke --seed 1 --out " + quoted(dir));
  CHECK(again.code == 2);
  CHECK(has(again.out, "env.json"));
  fs::remove_all(dir);
}

TEST_CASE("apes transfer --env stack gives a bit-identical result.json for a seed") {
  const auto a = stack_stages_scratch("det-a"), b = stack_stages_scratch("det-b"),
             c = stack_stages_scratch("det-c");
  const std::string args =
      kTransfer + "--method apes-h1 --from " + quoted(stack_stages_bc_run()) + " --out ";
  REQUIRE(cli(args + quoted(a) + " --seed 3").code == 0);
  REQUIRE(cli(args + quoted(b) + " --seed 3").code == 0);
  REQUIRE(cli(args + quoted(c) + " --seed 4").code == 0);
  CHECK(without_wall_clock(read_json(a / "result.json")) ==
        without_wall_clock(read_json(b / "result.json")));
  CHECK(metrics_without_seconds(a / "metrics.csv") == metrics_without_seconds(b / "metrics.csv"));
  CHECK(metrics_without_seconds(a / "metrics.csv") != metrics_without_seconds(c / "metrics.csv"));
  for (const auto& d : {a, b, c}) fs::remove_all(d);
}

TEST_CASE("apes bc --env stack --resume refuses a run made with other environment settings") {
  const auto copy = stack_stages_scratch("bc-other-noise");
  fs::copy(stack_stages_bc_run(), copy, fs::copy_options::recursive);
  const auto before = file_bytes(copy / "result.json");
  auto env = read_json(copy / "env.json");
  env["expert_noise"] = 0.07;  // as if the demonstrations had been made with the earlier noise
  { std::ofstream(copy / "env.json") << env.dump(2) << "\n"; }
  const auto refused = cli(kBc + quoted(copy) + " --resume");
  INFO(refused.out);
  CHECK(refused.code == 2);
  CHECK(has(refused.out, "env.json differs from this command's at key 'expert_noise'"));
  CHECK(file_bytes(copy / "result.json") == before);  // the finished run is left as it was
  // A run made before env.json existed: accepted, with a note.
  fs::remove(copy / "env.json");
  const auto old = cli(kBc + quoted(copy) + " --resume");
  INFO(old.out);
  CHECK(old.code == 0);
  CHECK(has(old.out, "has no env.json"));
  CHECK(file_bytes(copy / "result.json") == before);
  fs::remove_all(copy);
}

TEST_CASE("interrupted stack runs resumed with --resume end as uninterrupted ones") {
  // --inject-nan stops a run (exit code 1) right after a training-state checkpoint; the resumed
  // run continues from that state without the NaN.
  SECTION("stage 1") {
    const auto cut = stack_stages_scratch("bc-cut");
    const auto stopped = cli(kBc + quoted(cut) + " --inject-nan 16");
    INFO(stopped.out);
    REQUIRE(stopped.code == 1);
    REQUIRE(!fs::exists(cut / "result.json"));
    const auto r = cli(kBc + quoted(cut) + " --resume");
    INFO(r.out);
    REQUIRE(r.code == 0);
    CHECK(has(r.out, "resuming at update 16"));
    CHECK(without_wall_clock(read_json(cut / "result.json")) ==
          without_wall_clock(read_json(stack_stages_bc_run() / "result.json")));
    check_same_files(cut / "checkpoint", stack_stages_bc_run() / "checkpoint");
    fs::remove_all(cut);
  }
  SECTION("stage 2") {
    for (const char* method : {"apes", "rec-sac"}) {
      INFO(method);
      const auto whole = stack_stages_scratch("tr-whole"), cut = stack_stages_scratch("tr-cut");
      const std::string common = kTransfer + "--method " + method + " --seed 5 --from " +
                                 quoted(stack_stages_bc_run()) + " --out ";
      REQUIRE(cli(common + quoted(whole)).code == 0);
      const auto stopped = cli(common + quoted(cut) + " --inject-nan 200");
      INFO(stopped.out);
      REQUIRE(stopped.code == 1);
      const auto r = cli(common + quoted(cut) + " --resume");
      INFO(r.out);
      REQUIRE(r.code == 0);
      CHECK(has(r.out, "resuming at env step 260"));
      CHECK(without_wall_clock(read_json(cut / "result.json")) ==
            without_wall_clock(read_json(whole / "result.json")));
      CHECK(metrics_without_seconds(cut / "metrics.csv") ==
            metrics_without_seconds(whole / "metrics.csv"));
      check_same_files(cut / "checkpoint", whole / "checkpoint");
      fs::remove_all(whole);
      fs::remove_all(cut);
    }
  }
}

TEST_CASE(
    "a stage-1 run of another env, or a corridor task, is refused on stack with exit code 2") {
  const auto corridor_bc = stack_stages_scratch("corridor-bc"),
             out = stack_stages_scratch("refused");
  REQUIRE(cli("bc --env corridor --preset smoke --seed 1 --out " + quoted(corridor_bc)).code == 0);
  struct Case {
    std::string args, message;
  };
  const Case cases[] = {
      {kTransfer + "--method apes --from " + quoted(corridor_bc),
       "made on environment \"corridor\", not stack"},
      {"transfer --env corridor --task sparse-2 --preset smoke --method apes --from " +
           quoted(stack_stages_bc_run()),
       "made on environment \"stack\", not corridor"},
      {"transfer --env stack --task sparse-2 --preset smoke --method apes --from " +
           quoted(stack_stages_bc_run()),
       "unknown task 'sparse-2' for environment 'stack'; valid tasks: blocks-4"},
      {kTransfer + "--method apes", "--from"},
      {"bc --env stack --preset smoke --set high_depth=24", "must be 5"},
  };
  for (const auto& c : cases) {
    const auto r = cli(c.args + " --out " + quoted(out));
    INFO(c.args << "\n" << r.out);
    CHECK(r.code == 2);
    CHECK(has(r.out, c.message));
    CHECK(!fs::exists(out / "result.json"));
  }
  // A corridor run resumed as a stack run: another config (pi^H's depth first).
  const auto r = cli(kBc + quoted(corridor_bc) + " --resume");
  CHECK(r.code == 2);
  CHECK(has(r.out, "differs from this command's"));
  fs::remove_all(corridor_bc);
  fs::remove_all(out);
}

TEST_CASE("apes sweep plans and runs stack groups") {
  const auto dir = stack_stages_scratch("sweep");
  fs::create_directories(dir);
  const fs::path spec = dir / "spec.json";
  std::ofstream(spec) << R"({"name": "stack-smoke", "preset": "smoke", "seeds": [0],
    "groups": [{"env": "stack", "tasks": ["blocks-4"], "methods": ["apes", "rec-sac"]},
               {"env": "stack", "seeds": [1]}]})";
  const auto plan = cli("sweep " + quoted(spec) + " --out " + quoted(dir / "out") + " --dry-run");
  INFO(plan.out);
  REQUIRE(plan.code == 0);
  CHECK(has(plan.out, "bc --env stack --preset smoke --seed 0 --out bc/stack/seed-0"));
  CHECK(has(plan.out, "bc --env stack --preset smoke --seed 1 --out bc/stack/seed-1"));
  CHECK(has(plan.out,
            "transfer --env stack --task blocks-4 --method apes --from bc/stack/seed-0 "
            "--preset smoke --seed 0 --out stack/blocks-4/apes/seed-0"));
  CHECK(has(plan.out, "4 runs"));
  // A group's environment settings go to its stage-1 runs (under its stage1_tag) and its
  // transfers; checked by name before anything runs.
  std::ofstream(dir / "env-set.json") << R"({"name": "x", "preset": "smoke", "groups": [
    {"env": "stack", "tasks": ["blocks-4"], "methods": ["apes"], "tag": "noise-02",
     "stage1_tag": "noise-02", "env_set": ["expert_noise=0.2"]}]})";
  auto e =
      cli("sweep " + quoted(dir / "env-set.json") + " --out " + quoted(dir / "x") + " --dry-run");
  INFO(e.out);
  CHECK(e.code == 0);
  CHECK(has(e.out, "--out bc/stack@noise-02/seed-0 --env-set expert_noise=0.2"));
  CHECK(has(e.out, "--out stack/blocks-4/apes@noise-02/seed-0 --env-set expert_noise=0.2"));
  for (const auto& [group, message] : std::vector<std::pair<std::string, std::string>>{
           {R"({"env": "stack", "env_set": ["expert_noise=0.2"]})", "need a stage1_tag"},
           {R"({"env": "stack", "stage1_tag": "t", "env_set": ["tube=3"]})",
            "stack has no setting 'tube'; valid settings: expert_noise"},
           {R"({"env": "stack", "stage1_tag": "t", "env_set": ["expert_noise"]})",
            "is not KEY=VALUE"},
           {R"({"env": "corridor", "stage1_tag": "t", "env_set": ["expert_noise=0.2"]})",
            "corridor has no setting 'expert_noise'; valid settings: w, otherwise"}}) {
    std::ofstream(dir / "bad-env-set.json") << R"({"name": "x", "groups": [)" << group << "]}";
    e = cli("sweep " + quoted(dir / "bad-env-set.json") + " --out " + quoted(dir / "x") +
            " --dry-run");
    INFO(group << ": " << e.out);
    CHECK(e.code == 2);
    CHECK(has(e.out, message));
  }
  // A corridor task in a stack group, and an override that no stack preset knows.
  std::ofstream(dir / "bad-task.json")
      << R"({"name": "x", "groups": [{"env": "stack", "tasks": ["sparse-2"], "methods": ["apes"]}]})";
  auto r =
      cli("sweep " + quoted(dir / "bad-task.json") + " --out " + quoted(dir / "x") + " --dry-run");
  CHECK(r.code == 2);
  CHECK(has(r.out, "unknown task 'sparse-2' for environment 'stack'; valid tasks: blocks-4"));
  std::ofstream(dir / "bad-set.json")
      << R"({"name": "x", "stage1_set": ["high_depth=24"], "groups": [{"env": "stack"}]})";
  r = cli("sweep " + quoted(dir / "bad-set.json") + " --out " + quoted(dir / "x") + " --dry-run");
  CHECK(r.code == 2);
  CHECK(has(r.out, "stage1_set"));

  const auto run = cli("sweep " + quoted(spec) + " --out " + quoted(dir / "out") + " --jobs 2");
  INFO(run.out);
  REQUIRE(run.code == 0);
  for (const char* id : {"bc/stack/seed-0", "bc/stack/seed-1", "stack/blocks-4/apes/seed-0",
                         "stack/blocks-4/rec-sac/seed-0"})
    CHECK(fs::exists(dir / "out" / id / "result.json"));
  CHECK(has(run.out, "3.36"));  // the summary's paper column
  const auto index = read_json(dir / "out" / "sweep-stack-smoke.json");
  CHECK(index.at("counts").at("done") == 4);
  fs::remove_all(dir);
}
#endif
