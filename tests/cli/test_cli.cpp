// Runs the built `apes` executable (its path comes from tests/cli/extra.cmake) and checks its
// output, its JSON and its exit codes.
#include <sys/wait.h>

#include <array>
#include <catch2/catch.hpp>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "../support/run_cli.hpp"

#ifdef APES_CLI
namespace {
using apes::test::cli;

using apes::test::Run;

// Runs `apes <args>`; `streams` is appended to the shell command (e.g. "2>&1", "2>/dev/null").

bool contains(const std::string& s, const std::string& what) {
  return s.find(what) != std::string::npos;
}

}  // namespace

TEST_CASE("apes expert --json prints one object with the expert's statistics on sparse-2") {
  const Run r = cli("expert --env corridor --task sparse-2 --episodes 100 --json", "2>/dev/null");
  REQUIRE(r.code == 0);
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"env", "task", "episodes", "return_mean", "return_std", "success_rate"})
    CHECK(j.contains(key));
  CHECK(j["env"] == "corridor");
  CHECK(j["task"] == "sparse-2");
  CHECK(j["episodes"] == 100);
  CHECK(j["return_mean"].get<double>() == 1.0);
  CHECK(j["return_std"].get<double>() == 0.0);
  CHECK(j["success_rate"].get<double>() == 1.0);
}

TEST_CASE("apes expert earns 8 on semi-sparse-4 and 4 on random source tasks") {
  const auto j4 = nlohmann::json::parse(
      cli("expert --env corridor --task semi-sparse-4 --episodes 50 --seed 9 --json", "").out);
  CHECK(j4["return_mean"].get<double>() == 8.0);
  CHECK(j4["length_mean"].get<double>() == 48.0);
  CHECK(j4["seed"] == 9);
  const auto js =
      nlohmann::json::parse(cli("expert --env corridor --task source --episodes 200 --json").out);
  CHECK(js["return_mean"].get<double>() == 4.0);
  CHECK(js["success_rate"].get<double>() == 1.0);
}

TEST_CASE("apes expert on pendulum reports no success rate and is reproducible by seed") {
  const Run a = cli("expert --env pendulum --episodes 20 --seed 5 --json");
  const Run b = cli("expert --env pendulum --episodes 20 --seed 5 --json");
  const Run c = cli("expert --env pendulum --episodes 20 --seed 6 --json");
  REQUIRE(a.code == 0);
  const auto j = nlohmann::json::parse(a.out);
  CHECK(j["task"] == "none");
  CHECK(j["success_rate"].is_null());
  CHECK(j["return_mean"].get<double>() > -300.0);
  CHECK(j["return_std"].get<double>() > 0.0);
  CHECK(a.out == b.out);
  CHECK(a.out != c.out);
}

TEST_CASE("apes expert prints a readable summary without --json") {
  const Run r = cli("expert --env corridor --task sparse-2 --episodes 10");
  CHECK(r.code == 0);
  CHECK(contains(r.out, "return"));
  CHECK(contains(r.out, "mean 1.0000"));
  CHECK(contains(r.out, "success rate  1.0000"));
}

TEST_CASE("an unknown environment is a usage error that lists the valid names") {
  const Run r = cli("expert --env mujoco --task sparse-2");
  CHECK(r.code == 2);
  CHECK(contains(r.out, "unknown environment 'mujoco'"));
  CHECK(contains(r.out, "corridor"));
  CHECK(contains(r.out, "pendulum"));
  CHECK(cli("expert --env mujoco", "2>/dev/null").out.empty());  // the message is on stderr
}

TEST_CASE("an unknown task is a usage error that lists the valid names") {
  const Run r = cli("expert --env corridor --task sparse-5");
  CHECK(r.code == 2);
  CHECK(contains(r.out, "unknown task 'sparse-5'"));
  CHECK(contains(r.out, "sparse-2"));
  CHECK(contains(r.out, "semi-sparse-4"));
  CHECK(contains(r.out, "source"));
  const Run p = cli("expert --env pendulum --task semi-sparse-4");
  CHECK(p.code == 2);
  CHECK(contains(p.out, "none"));
}

TEST_CASE("bad values and unknown subcommands exit with code 2") {
  CHECK(cli("expert --episodes 0").code == 2);
  CHECK(cli("expert --episodes many").code == 2);
  CHECK(cli("expert --no-such-option").code == 2);
  const Run r = cli("bogus");
  CHECK(r.code == 2);
  CHECK(contains(r.out, "valid subcommands: expert"));
  CHECK(cli("").code == 2);
}

TEST_CASE("apes --help and apes expert --help describe every subcommand and option") {
  const Run top = cli("--help");
  CHECK(top.code == 0);
  CHECK(contains(top.out, "expert"));
  CHECK(contains(top.out, "--version"));
  const Run sub = cli("expert --help");
  CHECK(sub.code == 0);
  for (const char* opt : {"--env", "--task", "--episodes", "--seed", "--json", "sparse-2",
                          "semi-sparse-4", "pendulum", "Examples"})
    CHECK(contains(sub.out, opt));
}
#endif
