// io/size_limits.hpp (issue 33, section 3): a network's layers, parameters and the activations of
// one update are bounded before anything is allocated, and every preset is inside the bounds.
#include <catch2/catch.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "apes/io/size_limits.hpp"
#include "apes/algo/stage1_config.hpp"
#include "apes/algo/stage2_config.hpp"
#include "apes/paper/presets.hpp"

using apes::io::network_size_problem;
using Catch::Matchers::Contains;

TEST_CASE("every preset of both stages is inside the size limits") {
  for (const char* preset : {"paper", "quick", "smoke"}) {
    INFO(preset);
    for (const char* env : {"corridor", "stack"})
      CHECK(!apes::Stage1Config(apes::paper::stage1_preset(preset, env)).size_problem());
    for (const char* task : {"sparse-2", "semi-sparse-4", "blocks-4"})
      for (const bool prior : {true, false})
        CHECK(!apes::Stage2Config(apes::paper::stage2_preset(preset, task, prior)).size_problem());
  }
}

TEST_CASE("a network with too many layers, parameters or activations is named with its key") {
  CHECK(!network_size_problem("high_hidden", {512, 512}, 128));
  const std::vector<std::int64_t> deep(apes::io::kMaxLayers + 1, 1);
  CHECK(!network_size_problem("k", std::vector<std::int64_t>(apes::io::kMaxLayers, 1), 1));
  CHECK_THAT(network_size_problem("high_hidden", deep, 1).value_or(""),
             Contains("\"high_hidden\" has 17 layers, but may have at most 16"));
  CHECK_THAT(network_size_problem("critic_hidden", {65536, 65536}, 1).value_or(""),
             Contains("\"critic_hidden\" asks for about 4429317120 parameters"));
  CHECK_THAT(network_size_problem("low_hidden", {4096, 4096}, 6000).value_or(""),
             Contains("\"low_hidden\" with \"batch_episodes\" 6000 asks for about 4915200000"));
  // The config files apply it to each of their networks.
  apes::Stage2Config cfg(apes::paper::stage2_preset("smoke", "sparse-2", true));
  cfg.critic_hidden = {40000, 40000};
  CHECK_THAT(cfg.size_problem().value_or(""), Contains("\"critic_hidden\""));
}
