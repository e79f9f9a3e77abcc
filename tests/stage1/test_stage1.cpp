#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>

#include "apes/algo.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/methods.hpp"
#include "apes/paper/corridor.hpp"

namespace {
using E = apes::CorridorMaze<>;
using Trainer = apes::methods::trainer_for<apes::Stage1, E, apes::paper::CorridorPolicy,
                                           apes::methods::Stage1Priors>::type;
}  // namespace

TEST_CASE("stage 1 on the smoke preset lowers the losses and clones better than random") {
  apes::Stage1Config c = apes::stage1_preset("smoke");
  c.seed = 5;
  Trainer trainer(c);
  trainer.collect(c.warmup_episodes);
  const apes::Stage1Losses first = trainer.update();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<double> nll;
  trainer.train([&](const apes::Stage1Progress& p) { nll.push_back(p.losses->nll); });
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const apes::Stage1Result r = trainer.evaluate();
  std::cout << "smoke: " << r.updates << " updates in " << secs << " s, nll " << first.nll << " -> "
            << r.final_nll << ", return " << r.policy_return_mean << " (expert "
            << r.expert_return_mean << ", random " << r.random_return_mean << ")\n";
  for (const auto& p : r.priors)
    std::cout << "  " << p.name << " kl " << p.kl << " H " << p.mask_entropy_log10 << "\n";
  CHECK(r.final_nll < first.nll);
  CHECK(r.policy_return_mean > r.random_return_mean);
  CHECK(r.expert_return_mean == Approx(4.0));  // two corridors: two half and two full cycles
  REQUIRE(r.priors.size() == 7);
  for (std::size_t i = 0; i < r.priors.size(); ++i) {
    CHECK(std::isfinite(r.priors[i].kl));
    CHECK(r.priors[i].kl < first.prior_kl[i]);
  }
}

TEST_CASE("stage 1 trains pi^H of any history depth, and the config must say the same depth") {
  using Depth8 = apes::Stage1<E, apes::methods::PolicyOfDepth<8>, apes::methods::Apes>;
  apes::Stage1Config c = apes::stage1_preset("smoke");
  c.high_depth = 8;
  REQUIRE(!c.validate());
  Depth8 t(c);
  t.train();
  const apes::Stage1Result r = t.evaluate();
  CHECK(std::isfinite(r.final_nll));
  CHECK(r.expert_return_mean > 0);
  c.high_depth = 24;  // valid in itself, but not this trainer's depth
  CHECK_THROWS_WITH(Depth8(c), Catch::Contains("high_depth 24"));
  c.high_depth = 0;
  CHECK(c.validate().value_or("") == "high_depth must be at least 1");
}
