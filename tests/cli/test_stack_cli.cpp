// `apes expert --env stack` and `apes render` (the Bullet Stack domain's subcommands): statistics,
// determinism, task names, the PNG frames and the recorded trajectory.
#include <unistd.h>

#include <array>
#include <catch2/catch.hpp>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "../support/run_cli.hpp"

#if defined(APES_CLI) && defined(APES_CLI_STACK)
namespace {
using apes::test::cli;
using apes::test::has;
using apes::test::read_json;
using apes::test::Run;
using apes::test::scratch;

std::vector<unsigned char> read_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
std::uint32_t big_endian(const std::vector<unsigned char>& b, std::size_t at) {
  return (std::uint32_t{b[at]} << 24) | (std::uint32_t{b[at + 1]} << 16) |
         (std::uint32_t{b[at + 2]} << 8) | std::uint32_t{b[at + 3]};
}
}  // namespace

TEST_CASE("apes expert --env stack reports the expert's statistics and is reproducible by seed") {
  const Run a = cli("expert --env stack --task blocks-4 --episodes 2 --seed 3 --json", "");
  REQUIRE(a.code == 0);
  const auto j = nlohmann::json::parse(a.out);
  CHECK(j["env"] == "stack");
  CHECK(j["task"] == "blocks-4");
  CHECK(j["episodes"] == 2);
  CHECK(j["return_mean"].get<double>() >= 3.0);  // the expert stacks (nearly) all four
  CHECK(j["return_mean"].get<double>() <= 4.0);
  CHECK(j["success_rate"].get<double>() >= 0.5);
  CHECK(j["length_mean"].get<double>() > 40.0);  // four blocks take at least ~50 steps
  CHECK(j["length_mean"].get<double>() <= 65.0);
  // Every episode once by outcome: success or the cause of its failure (failure.hpp).
  std::size_t total = 0;
  for (const char* k : {"success", "grasp_failed", "dropped", "missed_tube", "off_tower",
                        "knocked_over", "timed_out"}) {
    REQUIRE(j["outcomes"].contains(k));
    total += j["outcomes"][k].get<std::size_t>();
    CHECK(j["outcome_rates"][k].get<double>() ==
          Approx(j["outcomes"][k].get<double>() / 2.0));
  }
  CHECK(total == 2);
  CHECK(j["outcomes"].size() == 7);
  CHECK(j["outcome_rates"]["success"].get<double>() == Approx(j["success_rate"].get<double>()));
  CHECK_FALSE(j.contains("expert_noise"));  // only with --noise
  // The same seed gives the same episodes; --out DIR also writes the object to result.json.
  const auto dir = scratch("stack-expert-" + std::to_string(getpid()));
  const Run b = cli("expert --env stack --task blocks-4 --episodes 2 --seed 3 --json --out '" +
                        dir.string() + "'",
                    "");
  CHECK(b.out == a.out);
  CHECK(read_json(dir / "result.json") == j);
  std::filesystem::remove_all(dir);

  const Run s = cli("expert --env stack --task source-1-3 --episodes 2 --json", "");
  REQUIRE(s.code == 0);
  const auto js = nlohmann::json::parse(s.out);
  CHECK(js["task"] == "source-1-3");
  CHECK(js["return_mean"].get<double>() >= 1.0);
  CHECK(js["length_mean"].get<double>() <= 35.0);  // the source horizon
  // --noise sets the expert's action noise; a noise-free expert stacks both blocks.
  const Run quiet = cli("expert --env stack --task source-0-1 --episodes 1 --noise 0 --json", "");
  REQUIRE(quiet.code == 0);
  const auto jq = nlohmann::json::parse(quiet.out);
  CHECK(jq["expert_noise"].get<double>() == 0.0);
  CHECK(jq["outcomes"]["success"] == 1);
  CHECK(cli("expert --env corridor --noise 0.1").code == 2);  // stack only
  const Run text = cli("expert --env stack --task source --episodes 1");
  CHECK(text.code == 0);
  CHECK(has(text.out, "expert on stack / source"));
  CHECK(has(text.out, "success rate"));
  CHECK(has(text.out, "outcomes"));
}

TEST_CASE("a bad stack task name exits with code 2 and lists the valid names") {
  for (const char* command : {"expert --env stack --task blocks-5",
                              "render --env stack --task blocks-5 --out /tmp/apes-never"}) {
    const Run r = cli(command);
    CHECK(r.code == 2);
    CHECK(has(r.out, "unknown task 'blocks-5'"));
    for (const char* name : {"blocks-4", "source", "source-0-1", "source-1-2", "source-2-3"})
      CHECK(has(r.out, name));
  }
  CHECK_FALSE(std::filesystem::exists("/tmp/apes-never/trajectory.json"));
  const Run env = cli("render --env corridor --out /tmp/apes-never");
  CHECK(env.code == 2);
  CHECK(has(env.out, "stack only"));
  CHECK(cli("render --env stack").code == 2);  // --out is required
  const Run help = cli("expert --help");
  CHECK(has(help.out, "stack"));
  CHECK(has(help.out, "source-2-3"));
}

TEST_CASE("apes render writes PNG frames of an expert episode and its trajectory") {
  const auto dir = scratch("render-" + std::to_string(getpid()));
  const Run r = cli("render --env stack --task source-0-1 --seed 1 --width 96 --height 72 --out '" +
                    dir.string() + "'");
  REQUIRE(r.code == 0);
  const auto j = read_json(dir / "trajectory.json");
  CHECK(j["task"] == "source-0-1");
  CHECK(j["success"] == true);
  const std::size_t length = j["length"].get<std::size_t>();
  CHECK(length <= 35);
  REQUIRE(j["steps"].size() == length + 1);  // the start state and one per step
  // At the end block 1 rests on block 0 on the pad, and the other two never moved.
  const auto& last = j["steps"].back()["blocks"];
  CHECK(std::abs(last[0][2].get<double>() - 0.025) < 0.015);
  CHECK(std::abs(last[1][2].get<double>() - 0.075) < 0.015);
  CHECK(std::abs(last[1][0].get<double>()) < 0.02);
  CHECK(last[2] == j["steps"][0]["blocks"][2]);
  // The gripper went down to the blocks (the TCP starts 0.235 m up).
  double lowest = 1;
  for (const auto& s : j["steps"]) lowest = std::min(lowest, s["tcp"][2].get<double>());
  CHECK(lowest < 0.05);

  const auto& frames = j["frames"];
  REQUIRE(frames.size() >= 4);  // start, carry-1, placed-1, carry-2, end
  CHECK(frames.front()["label"] == "start");
  CHECK(frames.back()["label"] == "end");
  constexpr std::array<unsigned char, 8> signature{0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  for (const auto& f : frames) {
    const auto bytes = read_bytes(dir / f["file"].get<std::string>());
    REQUIRE(bytes.size() > 33);
    CHECK(std::equal(signature.begin(), signature.end(), bytes.begin()));
    CHECK(std::string(bytes.begin() + 12, bytes.begin() + 16) == "IHDR");
    CHECK(big_endian(bytes, 16) == 96);  // width
    CHECK(big_endian(bytes, 20) == 72);  // height
    CHECK(bytes.size() > 1000);          // a picture, not a blank
  }
  // Different states draw different pictures.
  CHECK(read_bytes(dir / frames.front()["file"].get<std::string>()) !=
        read_bytes(dir / frames.back()["file"].get<std::string>()));
  std::filesystem::remove_all(dir);
}
#endif
