#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "apes/algo.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/algo/stage1_config.hpp"
#include "apes/methods.hpp"
#include "apes/paper/corridor.hpp"
#include "../support/run_cli.hpp"

namespace {
using E = apes::CorridorMaze<>;
using Trainer = apes::methods::trainer_for<apes::Stage1, E, apes::paper::CorridorPolicy,
                                           apes::methods::Stage1Priors>::type;

apes::Stage1Config tiny(std::uint64_t seed) {
  apes::Stage1Config c = apes::stage1_preset("smoke");
  c.seed = seed;
  c.episodes = 24;
  c.warmup_episodes = 8;
  c.kl_eval_episodes = 8;
  return c;
}

}  // namespace

TEST_CASE("presets hold the paper's values and unknown presets are errors") {
  const apes::Stage1Config paper = apes::stage1_preset("paper");
  CHECK(paper.lr == 3e-4);
  CHECK(paper.batch_episodes == 128);
  CHECK(paper.episodes == 4000);
  CHECK(paper.dagger_rate == 0.1);
  CHECK(paper.beta_z_u == 1e-3);
  CHECK(paper.beta_a_u == 1e-2);
  CHECK(paper.alpha_m == 0.1);
  CHECK(paper.high_hidden == std::vector<std::int64_t>{512, 512});
  CHECK(apes::stage1_preset("quick").total_updates() > 0);
  CHECK_THROWS_AS(apes::stage1_preset("fast"), apes::Error);
}

TEST_CASE("the stage 1 config binds to JSON with strict keys") {
  apes::Stage1Config cfg(apes::stage1_preset("quick"));
  const nlohmann::json j = apes::io::to_json(cfg);
  CHECK(j.at("mask_lr") == 5e-2);
  CHECK(j.at("high_hidden") == nlohmann::json::array({128, 128}));
  apes::io::from_json(nlohmann::json{{"lr", 1e-3}, {"low_hidden", {64}}}, cfg, "test.json");
  CHECK(cfg.lr == 1e-3);
  CHECK(cfg.low_hidden == std::vector<std::int64_t>{64});
  CHECK(cfg.batch_episodes == 32);  // untouched keys keep the preset
  try {
    apes::io::from_json(nlohmann::json{{"mask_lrr", 1.0}}, cfg, "test.json");
    FAIL("an unknown key must throw");
  } catch (const apes::Error& e) {
    CHECK(std::string(e.what()).find("mask_lrr") != std::string::npos);
    CHECK(std::string(e.what()).find("test.json") != std::string::npos);
  }
  CHECK_THROWS_AS(apes::io::from_json(nlohmann::json{{"lr", "fast"}}, cfg, "t"), apes::Error);
  CHECK_THROWS_AS(apes::io::from_json(nlohmann::json{{"latents", 8}}, cfg, "t"), apes::Error);
  CHECK_THROWS_AS(apes::io::from_json(nlohmann::json{{"dagger_rate", 2}}, cfg, "t"), apes::Error);
  CHECK(cfg.lr == 1e-3);  // a failed overlay changes nothing
}

TEST_CASE("the method registry maps names to the stage 1 priors") {
  using apes::methods::Stage1Priors;
  const auto names = apes::methods::names(Stage1Priors{});
  REQUIRE(names.size() == 7);
  CHECK(names[0] == "apes");
  CHECK(names[6] == "apes-h1-flat");
  std::string level;
  apes::methods::with_method(Stage1Priors{}, "apes-h1-kl-a", [&](auto m) {
    level = std::string(apes::to_string(decltype(m)::type::prior::kl_level));
  });
  CHECK(level == "a");
  CHECK_THROWS_AS(apes::methods::with_method(Stage1Priors{}, "apes-h2", [](auto) {}), apes::Error);
}

TEST_CASE("stage 1 is reproducible from its seed") {
  Trainer a(tiny(9)), b(tiny(9)), c(tiny(10));
  a.train();
  b.train();
  c.train();
  const auto ra = a.evaluate(), rb = b.evaluate(), rc = c.evaluate();
  CHECK(ra.final_nll == rb.final_nll);
  for (std::size_t i = 0; i < ra.priors.size(); ++i) CHECK(ra.priors[i].kl == rb.priors[i].kl);
  CHECK(ra.final_nll != rc.final_nll);
}

TEST_CASE("a stage 1 checkpoint restores the policy and every prior") {
  const auto dir = apes::test::scratch("stage1-checkpoint");
  Trainer a(tiny(3));
  a.train();
  const auto ra = a.evaluate();
  a.save_checkpoint(dir);
  for (const char* f : {"pi_h.params", "pi_l.params", "apes.params", "apes-h1-flat.params"})
    CHECK(std::filesystem::exists(dir / f));
  apes::Stage1Config other = tiny(4);  // different initial weights
  Trainer b(other);
  b.collect(8);
  b.load_checkpoint(dir);
  const auto w_a = a.policy().high().parameters()[0]->value;
  CHECK((b.policy().high().parameters()[0]->value - w_a).cwiseAbs().maxCoeff() == 0);
  CHECK(
      (b.prior<0>().high().mask().parameter().value - a.prior<0>().high().mask().parameter().value)
          .cwiseAbs()
          .maxCoeff() == 0);
  // The restored mask reports the same entropy as the trained one.
  CHECK(b.prior<0>().mask_entropy_log10() == Approx(ra.priors[0].mask_entropy_log10));
  // A checkpoint of another size does not load.
  apes::Stage1Config wide = tiny(3);
  wide.prior_hidden = {16};
  Trainer w(wide);
  CHECK_THROWS_AS(w.load_checkpoint(dir), apes::Error);
  std::filesystem::remove_all(dir);
}

TEST_CASE("the attention mask is reported per dimension with its layout") {
  Trainer a(tiny(2));
  a.train();
  const auto mask = a.attention("apes");
  REQUIRE(mask.size() == 140);
  double total = 0, biggest = 0;
  for (const auto& m : mask) {
    total += m.probability;
    biggest = std::max(biggest, m.weight);
    CHECK(m.weight >= 0);
    CHECK(m.weight <= 1);
  }
  CHECK(total == Approx(1.0));
  CHECK(biggest == 1.0);
  CHECK(mask.front().dim == apes::InputDim{apes::InputPart::observation, 0, 19});
  CHECK(a.attention("apes-h20").empty());
}

TEST_CASE("the attention mask stays uniform until its delay has passed") {
  apes::Stage1Config c = tiny(2);
  c.mask_delay = 1000;  // more than the run's updates
  Trainer a(c);
  a.train();
  CHECK(a.prior<0>().mask_entropy_log10() == Approx(std::log10(140.0)));
  c.mask_delay = 0;
  Trainer b(c);
  b.train();
  CHECK(b.prior<0>().mask_entropy_log10() < std::log10(140.0) - 1e-3);
}

TEST_CASE("a non-finite prior loss stops stage 1 naming the prior, the loss and the update") {
  Trainer t(tiny(5));
  t.collect(8);
  t.update();
  const std::string name(Trainer::prior_names()[1]);
  t.prior<1>().parameters().back()->value(0, 0) = NAN;
  CHECK_THROWS_WITH(t.update(),
                    Catch::Contains("numerical fault in prior " + name + ": KL = nan") &&
                        Catch::Contains("at update 2 (after 8 episodes)"));
}

TEST_CASE("a stage 1 trainer restored from its training state continues bit-identically") {
  // A writer and reader in memory with io::CheckpointWriter's and io::Checkpoint's interface.
  struct Store {
    std::map<std::string, std::vector<std::uint8_t>, std::less<>> bytes;
    std::map<std::string, nlohmann::json, std::less<>> json;
    void add_parameters(std::string_view n, const apes::nn::ParameterList<apes::Real>& p,
                        const nlohmann::json& meta) {
      bytes[std::string(n)] = apes::nn::parameters_to_cbor(p, meta);
    }
    void add_json(std::string_view n, const nlohmann::json& j) { json[std::string(n)] = j; }
    void add_bytes(std::string_view n, std::span<const std::uint8_t> b) {
      bytes[std::string(n)].assign(b.begin(), b.end());
    }
    void load_parameters(std::string_view n, apes::nn::ParameterList<apes::Real>& p) const {
      apes::nn::parameters_from_cbor(bytes.find(n)->second, p, n);
    }
    nlohmann::json read_json(std::string_view n) const { return json.find(n)->second; }
    std::vector<std::uint8_t> read_bytes(std::string_view n) const { return bytes.find(n)->second; }
  };
  apes::Stage1Config c = tiny(6);
  c.checkpoint_every = 4;
  Trainer whole(c), cut(c);
  whole.train();
  Store store;
  int checkpoints = 0;
  struct Stop {};
  try {
    cut.train({}, [&] {
      store = Store{};
      cut.save_state(store);
      if (++checkpoints == 2) throw Stop{};
    });
  } catch (const Stop&) {
  }
  CHECK(cut.updates() == 8);
  Trainer resumed(c);  // the run's config (its evaluation streams derive from the seed)
  resumed.load_state(store);
  resumed.train();
  const auto a = whole.evaluate(), b = resumed.evaluate();
  CHECK(a.final_nll == b.final_nll);
  for (std::size_t i = 0; i < a.priors.size(); ++i) CHECK(a.priors[i].kl == b.priors[i].kl);
  CHECK(a.policy_return_mean == b.policy_return_mean);
  CHECK(resumed.updates() == whole.updates());
}
