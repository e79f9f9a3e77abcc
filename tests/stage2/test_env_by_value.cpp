// The trainers take the environment by value: settings given to its constructor reach every
// episode of stage 1 and stage 2, and an environment without a default constructor trains
// through both. A copy of a default-constructed environment trains exactly as before.
#include <catch2/catch.hpp>
#include <concepts>
#include <filesystem>
#include <string>

#include "apes/algo.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/methods.hpp"
#include "apes/paper/corridor.hpp"
#include "apes/paper/presets.hpp"

namespace {

/// CorridorMaze whose rewards are multiplied by a factor fixed at construction; it has no default
/// constructor, so the trainers can only copy the one they are given.
struct ScaledMaze : apes::CorridorMaze<> {
  explicit ScaledMaze(apes::Real f) : factor(f) {}
  constexpr apes::StepResult<obs_dim> step(const Action& a) {
    apes::StepResult<obs_dim> r = apes::CorridorMaze<>::step(a);
    r.reward *= factor;
    return r;
  }
  apes::Real factor;
};
static_assert(!std::default_initializable<ScaledMaze>);

/// The same with the factor 1 and a default constructor.
struct DefaultMaze : ScaledMaze {
  DefaultMaze() : ScaledMaze(1) {}
};
static_assert(apes::TaskEnvironment<ScaledMaze> && apes::ExpertEnvironment<ScaledMaze>);

using ScaledStage1 = apes::Stage1<ScaledMaze, apes::paper::CorridorPolicy, apes::methods::Apes>;

apes::Stage1Result scaled_stage1(apes::Real factor) {
  apes::Stage1Config c = apes::stage1_preset("smoke");
  c.seed = 5;
  c.eval_episodes_per_task = 1;
  ScaledStage1 t(c, ScaledMaze(factor));
  t.train();
  return t.evaluate();
}

}  // namespace

TEST_CASE("stage 1 copies the environment it is given: its settings reach every episode") {
  const apes::Stage1Result one = scaled_stage1(1), three = scaled_stage1(3);
  // Cloning does not see rewards: the same networks, the same losses ...
  CHECK(one.final_nll == three.final_nll);
  REQUIRE(one.priors.size() == 1);
  CHECK(one.priors[0].kl == three.priors[0].kl);
  // ... but every evaluation episode was scored by the scaled environment.
  CHECK(one.expert_return_mean > 0);
  CHECK(three.expert_return_mean == Approx(3 * one.expert_return_mean));
  CHECK(three.policy_return_mean == Approx(3 * one.policy_return_mean));
  REQUIRE(three.source_tasks.size() == ScaledMaze::source_tasks().size());
  CHECK(three.source_tasks[0].expert_return_mean ==
        Approx(3 * one.source_tasks[0].expert_return_mean));
}

TEST_CASE(
    "stage 2 copies the environment it is given, and a copy of the default one changes nothing") {
  apes::Stage2Config c = apes::paper::stage2_preset("smoke", "sparse-2");
  c.seed = 2;
  const auto task = apes::CorridorMaze<>::transfer_task("sparse-2");
  // One trainer type, once on a default-constructed environment (the argument left out) and once
  // on one given by value: the same run, bit for bit. (The same instantiation on both sides: the
  // library's precompiled trainers are compiled at another optimisation level than this test, so
  // their bits are compared by scripts/same-numbers.sh instead.)
  using T =
      apes::methods::Transfer<DefaultMaze, apes::methods::RecSac, apes::paper::kCorridorDepth>;
  T plain(c, task);
  plain.train();
  T same(c, task, nullptr, DefaultMaze());
  same.train();
  const apes::Stage2Result a = plain.result(), b = same.result();
  CHECK(a.return_mean == b.return_mean);
  CHECK(a.curve == b.curve);
  // The critic saw the same transitions and rewards: one more update gives the same loss.
  const double la = plain.update().critic, lb = same.update().critic;
  CHECK(la == lb);
  // A factor of 0 reaches collection and evaluation of an environment without a default
  // constructor: nothing is ever rewarded.
  apes::methods::Transfer<ScaledMaze, apes::methods::RecSac, apes::paper::kCorridorDepth> zero(
      c, task, nullptr, ScaledMaze(0));
  zero.train();
  CHECK(zero.result().return_mean == 0);
  REQUIRE(!zero.result().curve.empty());
  for (const auto& [steps, ret] : zero.result().curve) CHECK(ret == 0);
}
