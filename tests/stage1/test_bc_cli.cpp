// Runs the built `apes bc` on the smoke preset and checks its files and exit codes.
#include <sys/wait.h>

#include <array>
#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "../support/run_cli.hpp"
#include "apes/env/corridor_maze.hpp"

#ifdef APES_CLI
namespace {
using apes::test::Run;
using apes::test::cli;
nlohmann::json read(const std::filesystem::path& p) { return apes::test::read_json(p); }
std::filesystem::path scratch(const std::string& name) {
  return apes::test::scratch("bc-cli-" + name);
}
}  // namespace

TEST_CASE("apes bc on the smoke preset writes its config, checkpoint, result and attention") {
  const auto dir = scratch("smoke");
  const Run r = cli("bc --env corridor --preset smoke --seed 3 --out '" + dir.string() +
                    "' --set episodes=48");
  INFO(r.out);
  REQUIRE(r.code == 0);
  CHECK(r.out.find("apes-h1-flat") != std::string::npos);  // the result table
  const auto cfg = read(dir / "config.json");
  CHECK(cfg.at("episodes") == 48);
  CHECK(cfg.at("seed") == 3);
  const auto res = read(dir / "result.json");
  const auto& priors = res.at("priors");
  for (const char* name :
       {"apes", "apes-h20", "apes-h10", "apes-h1", "apes-s", "apes-h1-kl-a", "apes-h1-flat"}) {
    REQUIRE(priors.contains(name));
    CHECK(priors.at(name).at("kl").get<double>() > 0);
    CHECK(priors.at(name).contains("mask_entropy_log10"));
  }
  CHECK(priors.at("apes-s").at("kl_level") == "z");
  CHECK(priors.at("apes-h1-kl-a").at("kl_level") == "a");
  CHECK(res.at("expert_return_mean") == 4.0);
  CHECK(res.contains("policy_return_mean"));
  CHECK(res.contains("policy_success_rate"));
  // Per source task: the clone and the expert, whose means are the overall ones (one episode each).
  const auto& tasks = res.at("source_tasks");
  REQUIRE(tasks.size() == apes::CorridorMaze<>::source_tasks().size());
  double clone = 0, expert = 0;
  for (const auto& t : tasks) {
    CHECK(t.at("task").get<std::string>().rfind("source-", 0) == 0);
    CHECK(t.at("expert_success_rate") == 1.0);
    clone += t.at("policy_return_mean").get<double>() / double(tasks.size());
    expert += t.at("expert_return_mean").get<double>() / double(tasks.size());
  }
  CHECK(clone == Approx(res.at("policy_return_mean").get<double>()));
  CHECK(expert == Approx(4.0));
  CHECK(r.out.find("the deterministic clone on each source task") != std::string::npos);
  const auto att = read(dir / "attention.json");
  REQUIRE(att.at("dims").size() == 140);
  CHECK(att.at("dims")[0].at("kind") == "observation");
  CHECK(att.at("dims")[0].at("lag") == 19);
  for (const char* f : {"pi_h.params", "pi_l.params", "apes.params", "apes-h1-kl-a.params"})
    CHECK(std::filesystem::exists(dir / "checkpoint" / f));
  // The saved config reproduces the run.
  const auto again = scratch("again");
  const Run r2 =
      cli("bc --config '" + (dir / "config.json").string() + "' --out '" + again.string() + "'");
  REQUIRE(r2.code == 0);
  CHECK(read(again / "result.json").at("priors") == priors);
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(again);
}

TEST_CASE("apes bc rejects bad input with exit code 2 and a message naming it") {
  const auto dir = scratch("bad");
  const std::string out = " --out '" + dir.string() + "'";
  Run r = cli("bc --preset smoke --set mask_lrr=1" + out);
  CHECK(r.code == 2);
  CHECK(r.out.find("mask_lrr") != std::string::npos);
  r = cli("bc --preset fast" + out);
  CHECK(r.code == 2);
  CHECK(r.out.find("valid presets") != std::string::npos);
  r = cli("bc --env pendulum --preset smoke" + out);
  CHECK(r.code == 2);
  std::filesystem::create_directories(dir);
  {
    std::ofstream f(dir / "bad.json");
    f << R"({"lr": "big"})";
  }
  r = cli("bc --preset smoke --config '" + (dir / "bad.json").string() + "'" + out);
  CHECK(r.code == 2);
  CHECK(r.out.find("bad.json") != std::string::npos);
  CHECK(r.out.find("\"lr\"") != std::string::npos);
  CHECK(!std::filesystem::exists(dir / "result.json"));
  std::filesystem::remove_all(dir);
}
#endif
