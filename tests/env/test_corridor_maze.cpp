#include <array>
#include <catch2/catch.hpp>
#include <initializer_list>
#include <limits>
#include <set>
#include <string>
#include <string_view>

#include "apes/env.hpp"

namespace {
using Maze = apes::CorridorMaze<>;
using apes::Real;
using Move = Maze::Move;

// Actions placed in the middle of a corridor's bins (w = 0.9): deeper u = 0.2, gap u = 0.5,
// back u = 0.8, where a = (j + u) / 5.
constexpr Maze::Action deeper(int j) { return {static_cast<Real>((j + 0.2) / 5)}; }
constexpr Maze::Action gap(int j) { return {static_cast<Real>((j + 0.5) / 5)}; }
// Our former reading of "0, otherwise": an action in neither of the corridor's bins does nothing.
constexpr apes::CorridorMazeConfig kStay{.otherwise = apes::CorridorOtherwise::stay};
constexpr Maze::Action back(int j) { return {static_cast<Real>((j + 0.8) / 5)}; }

// Return of the expert on a named task, in a constant expression.
constexpr double expert_return(std::string_view task, std::uint64_t seed) {
  Maze env(Maze::transfer_task(task));
  apes::Rng rng(seed);
  return apes::rollout(env, apes::expert_policy(env), rng).ret;
}

constexpr apes::RolloutResult expert_rollout(const Maze::Task& task, std::uint64_t seed) {
  Maze env(task);
  apes::Rng rng(seed);
  return apes::rollout(env, apes::expert_policy(env), rng);
}

// Traverses the given corridors in this order (deeper l times, back l times each), ignoring the
// task; returns the reward earned.
constexpr double traverse(Maze::Task task, std::initializer_list<int> order) {
  Maze env(task);
  apes::Rng rng(0);
  env.reset(rng);
  double ret = 0;
  for (int j : order) {
    for (std::size_t i = 0; i < Maze::length; ++i) ret += env.step(deeper(j)).reward;
    for (std::size_t i = 0; i < Maze::length; ++i) ret += env.step(back(j)).reward;
  }
  return ret;
}

// Random actions for many steps, biased to the bins; true if every observation stays in [0, l]
// and at most one component is non-zero.
constexpr bool random_walk_stays_inside(std::uint64_t seed, int steps,
                                        apes::CorridorMazeConfig config = {}) {
  Maze env(Maze::make_task({0, 1, 2, 3, 4}, apes::CorridorReward::semi_sparse, 60000), config);
  apes::Rng rng(seed);
  env.reset(rng);
  for (int t = 0; t < steps; ++t) {
    // Mostly "deeper" so that the walls at l are hit, sometimes back or anything.
    const double r = rng.uniform();
    const int j = static_cast<int>(rng.below(5));
    Maze::Action a = r < 0.6 ? deeper(j) : r < 0.8 ? back(j) : Maze::Action{Real(rng.uniform())};
    if (env.in_hallway() == false && r < 0.6) a = deeper(static_cast<int>(env.corridor()));
    const auto s = env.step(a);
    int nonzero = 0;
    for (Real v : s.observation) {
      if (v < 0 || v > Real(Maze::length)) return false;
      nonzero += v != 0 ? 1 : 0;
    }
    if (nonzero > 1) return false;
    if (s.terminated || s.truncated)
      env.reset(rng);  // the ordering done (a teleport home can do it)
  }
  return true;
}
}  // namespace

// --- constant expressions --------------------------------------------------------------------
static_assert(expert_return("sparse-2", 1) == 1.0, "expert earns exactly 1 on sparse-2");
static_assert(expert_return("sparse-2", 99) == 1.0);
static_assert(expert_return("semi-sparse-4", 1) == 8.0, "expert earns exactly 8 on semi-sparse-4");
static_assert(expert_return("semi-sparse-4", 12345) == 8.0);
static_assert(expert_rollout(Maze::source_tasks()[7], 3).ret == 4.0 &&
                  expert_rollout(Maze::source_tasks()[7], 3).length == 24 &&
                  expert_rollout(Maze::source_tasks()[7], 3).success,
              "a source task takes the expert exactly 24 steps");
static_assert(expert_rollout(Maze::transfer_task("semi-sparse-4"), 5).length == 48 &&
              expert_rollout(Maze::transfer_task("semi-sparse-4"), 5).terminated);
static_assert(traverse(Maze::transfer_task("sparse-2"), {1, 0}) == 0.0,
              "a wrong ordering earns 0 on sparse-2");
static_assert(traverse(Maze::transfer_task("semi-sparse-4"), {1, 2, 3, 4}) == 0.0,
              "an ordering that never starts with corridor 0 earns 0 on semi-sparse-4");
static_assert(traverse(Maze::transfer_task("sparse-2"), {0, 1}) == 1.0);
static_assert(random_walk_stays_inside(1, 3000) && random_walk_stays_inside(2, 3000) &&
                  random_walk_stays_inside(1, 3000, kStay) &&
                  random_walk_stays_inside(2, 3000, kStay),
              "moves never leave [0, l]");

// --- tasks -----------------------------------------------------------------------------------
TEST_CASE("the source tasks are the 20 ordered pairs of distinct corridors") {
  const auto tasks = Maze::source_tasks();
  REQUIRE(tasks.size() == 20);
  std::set<std::pair<int, int>> pairs;
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    const auto& t = tasks[i];
    CHECK(t.length == 2);
    CHECK(t.order[0] != t.order[1]);
    CHECK(t.horizon == 24);
    CHECK(t.reward == apes::CorridorReward::semi_sparse);
    CHECK(t.id == static_cast<int>(i));
    pairs.insert({t.order[0], t.order[1]});
  }
  CHECK(pairs.size() == 20);
}

TEST_CASE("the transfer tasks are sparse-2 and semi-sparse-4 with the paper's lengths") {
  const auto s2 = Maze::transfer_task("sparse-2");
  CHECK(s2.length == 2);
  CHECK(s2.order[0] == 0);
  CHECK(s2.order[1] == 1);
  CHECK(s2.reward == apes::CorridorReward::sparse);
  CHECK(s2.horizon == 30);
  const auto s4 = Maze::transfer_task("semi-sparse-4");
  CHECK(s4.length == 4);
  for (int i = 0; i < 4; ++i) CHECK(s4.order[i] == i);
  CHECK(s4.reward == apes::CorridorReward::semi_sparse);
  CHECK(s4.horizon == 60);
  CHECK(Maze::task_name(s2) == "sparse-2");
  CHECK(Maze::task_name(Maze::source_tasks()[0]) == "source-0-1");
}

TEST_CASE("an unknown task name is an error that lists the valid names") {
  try {
    (void)Maze::transfer_task("sparse-3");
    FAIL("no exception");
  } catch (const apes::Error& e) {
    const std::string msg = e.what();
    CHECK(msg.find("sparse-3") != std::string::npos);
    CHECK(msg.find("sparse-2") != std::string::npos);
    CHECK(msg.find("semi-sparse-4") != std::string::npos);
  }
}

TEST_CASE("the task one-hot has one entry per catalogue task") {
  Maze env(Maze::source_tasks()[5]);
  auto k = env.task_one_hot();
  REQUIRE(k.size() == 22);
  for (std::size_t i = 0; i < k.size(); ++i) CHECK(k[i] == (i == 5 ? 1.0f : 0.0f));
  env.set_task(Maze::transfer_task("semi-sparse-4"));
  k = env.task_one_hot();
  CHECK(k[21] == 1.0f);
  CHECK(k[20] == 0.0f);
  // A custom task equal to a catalogue task shares its one-hot; another one has none.
  CHECK(Maze::make_task({0, 1}, apes::CorridorReward::sparse, 30).id == 20);
  CHECK(Maze::make_task({2, 0, 4}, apes::CorridorReward::sparse, 40).id == -1);
  CHECK_THROWS_AS(Maze::make_task({0, 5}, apes::CorridorReward::sparse, 30), apes::Error);
  CHECK_THROWS_AS(Maze::make_task({}, apes::CorridorReward::sparse, 30), apes::Error);
}

// --- dynamics --------------------------------------------------------------------------------
TEST_CASE("the bins follow appendix C.1 with w = 0.9") {
  Maze env;
  // Corridor 2 owns [0.4, 0.6): deeper [0.4, 0.49], gap (0.49, 0.51), back [0.51, 0.6).
  CHECK(env.bin(0.40f) == Maze::Bin{2, Move::deeper});
  CHECK(env.bin(0.489f) == Maze::Bin{2, Move::deeper});
  CHECK(env.bin(0.495f) == Maze::Bin{2, Move::none});
  CHECK(env.bin(0.505f) == Maze::Bin{2, Move::none});
  CHECK(env.bin(0.511f) == Maze::Bin{2, Move::back});
  CHECK(env.bin(0.599f) == Maze::Bin{2, Move::back});
  CHECK(env.bin(0.0f) == Maze::Bin{0, Move::deeper});
  CHECK(env.bin(1.0f) == Maze::Bin{4, Move::back});
  CHECK(env.bin(-0.3f) == Maze::Bin{0, Move::deeper});  // clipped to 0
  CHECK(env.bin(7.0f) == Maze::Bin{4, Move::back});     // clipped to 1
  // A narrower w widens the gap.
  Maze narrow(Maze::source_tasks()[0], {.w = 0.5});
  CHECK(narrow.bin(0.46f) == Maze::Bin{2, Move::none});
  CHECK(narrow.bin(0.44f) == Maze::Bin{2, Move::deeper});
  CHECK_THROWS_AS(Maze(Maze::source_tasks()[0], {.w = 0.0}), apes::Error);
  CHECK_THROWS_AS(Maze(Maze::source_tasks()[0], {.w = 1.5}), apes::Error);
}

TEST_CASE("the agent starts in the hallway and enters any corridor from it") {
  apes::Rng rng(0);
  for (int j = 0; j < 5; ++j) {
    Maze env;
    const auto s0 = env.reset(rng);
    for (Real v : s0) CHECK(v == 0);
    const auto s = env.step(deeper(j));
    for (int i = 0; i < 5; ++i) CHECK(s.observation[i] == (i == j ? 1.0f : 0.0f));
    CHECK(env.corridor() == static_cast<std::size_t>(j));
  }
}

TEST_CASE("in the hallway a back bin or a gap does nothing") {
  apes::Rng rng(0);
  Maze env;
  env.reset(rng);
  for (int j = 0; j < 5; ++j) {
    CHECK(env.step(back(j)).observation == Maze::Observation{});
    CHECK(env.step(gap(j)).observation == Maze::Observation{});
  }
  CHECK(env.in_hallway());
}

TEST_CASE("deeper, back and the gap move one step, one step back, or not at all (stay)") {
  apes::Rng rng(0);
  Maze env(Maze::make_task({0, 1}, apes::CorridorReward::semi_sparse, 100), kStay);
  env.reset(rng);
  env.step(deeper(3));
  CHECK(env.depth() == 1);
  env.step(deeper(3));
  env.step(deeper(3));
  CHECK(env.depth() == 3);
  CHECK(env.step(gap(3)).observation[3] == 3.0f);
  CHECK(env.step(back(3)).observation[3] == 2.0f);
  CHECK(env.step(deeper(3)).observation[3] == 3.0f);
}

TEST_CASE("walls: depth never exceeds l and backing out of depth 1 reaches the hallway") {
  apes::Rng rng(0);
  Maze env(Maze::make_task({0, 1}, apes::CorridorReward::semi_sparse, 100));
  env.reset(rng);
  for (int i = 0; i < 10; ++i) env.step(deeper(4));
  CHECK(env.depth() == 6);
  CHECK(env.observation()[4] == 6.0f);
  for (int i = 0; i < 6; ++i) env.step(back(4));
  CHECK(env.in_hallway());
  CHECK(env.step(back(4)).observation == Maze::Observation{});  // no move below 0
  CHECK(env.in_hallway());
}

TEST_CASE("in a corridor another corridor's bins are ignored (stay)") {
  apes::Rng rng(0);
  Maze env(Maze::make_task({0, 1}, apes::CorridorReward::semi_sparse, 100), kStay);
  env.reset(rng);
  env.step(deeper(2));
  env.step(deeper(2));
  for (int j : {0, 1, 3, 4}) {
    CHECK(env.step(deeper(j)).observation[2] == 2.0f);
    CHECK(env.step(back(j)).observation[2] == 2.0f);
  }
  CHECK(env.corridor() == 2);
  CHECK(env.depth() == 2);
}

TEST_CASE("semi-sparse: +1 at the correct half cycle and +1 at the correct full cycle") {
  apes::Rng rng(0);
  Maze env(Maze::transfer_task("semi-sparse-4"));
  env.reset(rng);
  double total = 0;
  for (int i = 0; i < 5; ++i) total += env.step(deeper(0)).reward;
  CHECK(total == 0);
  CHECK(env.step(deeper(0)).reward == 1.0f);  // reaches depth 6: half cycle
  CHECK(env.half_cycle_done());
  CHECK(env.step(deeper(0)).reward == 0.0f);  // pushing against the wall earns nothing more
  for (int i = 0; i < 5; ++i) CHECK(env.step(back(0)).reward == 0.0f);
  const auto s = env.step(back(0));  // back in the hallway: full cycle
  CHECK(s.reward == 1.0f);
  CHECK(env.progress() == 1);
  CHECK_FALSE(env.half_cycle_done());
  CHECK_FALSE(s.terminated);
}

TEST_CASE("a half cycle that is undone and redone earns once") {
  apes::Rng rng(0);
  Maze env(Maze::transfer_task("semi-sparse-4"));
  env.reset(rng);
  double total = 0;
  for (int i = 0; i < 6; ++i) total += env.step(deeper(0)).reward;
  total += env.step(back(0)).reward;
  total += env.step(deeper(0)).reward;
  CHECK(total == 1.0);
}

TEST_CASE("a wrong corridor earns nothing and does not advance the task") {
  apes::Rng rng(0);
  Maze env(Maze::transfer_task("semi-sparse-4"));
  env.reset(rng);
  double total = 0;
  for (int j : {2, 1}) {  // the ordering wants 0 first
    for (int i = 0; i < 6; ++i) total += env.step(deeper(j)).reward;
    for (int i = 0; i < 6; ++i) total += env.step(back(j)).reward;
  }
  CHECK(total == 0);
  CHECK(env.progress() == 0);
  // Entering the right corridor without reaching its end, then leaving, earns nothing either.
  for (int i = 0; i < 3; ++i) total += env.step(deeper(0)).reward;
  for (int i = 0; i < 3; ++i) total += env.step(back(0)).reward;
  CHECK(total == 0);
  CHECK(env.progress() == 0);
}

TEST_CASE("sparse: one reward when the ordering completes, and the episode terminates") {
  apes::Rng rng(0);
  Maze env(Maze::transfer_task("sparse-2"));
  env.reset(rng);
  double total = 0;
  apes::StepResult<5> last;
  for (int j : {0, 1}) {
    for (int i = 0; i < 6; ++i) total += (last = env.step(deeper(j))).reward;
    CHECK(total == 0);
    for (int i = 0; i < 6; ++i) total += (last = env.step(back(j))).reward;
  }
  CHECK(total == 1);
  CHECK(last.reward == 1.0f);
  CHECK(last.terminated);
  CHECK_FALSE(last.truncated);
  CHECK(env.success());
  CHECK_THROWS_AS(env.step(gap(0)), apes::Error);  // stepping a finished episode
}

TEST_CASE("the horizon truncates the episode") {
  apes::Rng rng(0);
  Maze env(Maze::transfer_task("sparse-2"));
  env.reset(rng);
  apes::StepResult<5> s;
  for (int t = 0; t < 30; ++t) {
    CHECK_FALSE(s.done());
    s = env.step(gap(0));
  }
  CHECK(s.truncated);
  CHECK_FALSE(s.terminated);
  CHECK_FALSE(env.success());
  env.reset(rng);  // reset starts over
  CHECK(env.time() == 0);
  CHECK_FALSE(env.step(gap(0)).done());
}

TEST_CASE("with l = 1 entering the target corridor is its half cycle") {
  using Short = apes::CorridorMaze<4, 1>;
  apes::Rng rng(0);
  Short env(Short::make_task({3, 1}, apes::CorridorReward::semi_sparse, 4));
  env.reset(rng);
  CHECK(env.step({static_cast<Real>(3.1 / 4)}).reward == 1.0f);
  CHECK(env.step({static_cast<Real>(3.9 / 4)}).reward == 1.0f);
  CHECK(env.step({static_cast<Real>(1.1 / 4)}).reward == 1.0f);
  const auto s = env.step({static_cast<Real>(1.9 / 4)});
  CHECK(s.reward == 1.0f);
  CHECK(s.terminated);
  CHECK(s.truncated);  // the last step is also the time limit
}

// --- the expert ------------------------------------------------------------------------------
TEST_CASE("the expert samples uniformly inside the optimal bin") {
  Maze env(Maze::transfer_task("semi-sparse-4"));
  apes::Rng rng(11);
  env.reset(rng);
  // In the hallway with corridor 0 next: deeper bin of corridor 0 = [0, 0.09].
  double lo = 1, hi = 0, sum = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const Real a = env.expert_action(rng)[0];
    CHECK(env.bin(a) == Maze::Bin{0, Move::deeper});
    lo = std::min(lo, double(a));
    hi = std::max(hi, double(a));
    sum += a;
  }
  CHECK(lo < 0.001);
  CHECK(hi > 0.089);
  CHECK(sum / n == Approx(0.045).margin(0.001));
}

TEST_CASE("the expert leaves a wrong corridor and heads back after the half cycle") {
  Maze env(Maze::transfer_task("semi-sparse-4"));
  apes::Rng rng(3);
  env.reset(rng);
  env.step(deeper(3));  // a wrong corridor
  CHECK(env.bin(env.expert_action(rng)[0]) == Maze::Bin{3, Move::back});
  env.step(back(3));
  CHECK(env.bin(env.expert_action(rng)[0]) == Maze::Bin{0, Move::deeper});
  for (int i = 0; i < 6; ++i) env.step(deeper(0));
  CHECK(env.bin(env.expert_action(rng)[0]) == Maze::Bin{0, Move::back});
  for (int i = 0; i < 6; ++i) env.step(back(0));
  CHECK(env.bin(env.expert_action(rng)[0]) == Maze::Bin{1, Move::deeper});
}

TEST_CASE("the expert solves every source task in exactly 24 steps for many seeds") {
  Maze env;
  apes::Rng rng(2024);
  for (const auto& task : Maze::source_tasks()) {
    env.set_task(task);
    for (int rep = 0; rep < 5; ++rep) {
      const auto r = apes::rollout(env, apes::expert_policy(env), rng);
      CHECK(r.ret == 4.0);
      CHECK(r.length == 24);
      CHECK(r.success);
    }
  }
}

TEST_CASE("uniform random actions rarely solve sparse-2") {
  Maze env(Maze::transfer_task("sparse-2"));
  apes::Rng rng(5);
  const auto stats = apes::evaluate(env, apes::uniform_policy<Maze>(), rng, 2000);
  CHECK(stats.success_rate() < 0.01);
  CHECK(stats.mean_length() == 30.0);
}

TEST_CASE("every bin's sampler covers the bin and never leaves it") {
  for (double w : {0.9, 0.5, 0.1}) {
    Maze env(Maze::source_tasks()[0], {.w = w});
    apes::Rng rng(17);
    for (std::size_t j = 0; j < 5; ++j)
      for (Move m : {Move::deeper, Move::back, Move::none}) {
        double lo = 2, hi = -1;
        for (int i = 0; i < 4000; ++i) {
          const Real a = env.sample_in_bin(j, m, rng)[0];
          REQUIRE(env.bin(a) == Maze::Bin{j, m});
          lo = std::min(lo, double(a));
          hi = std::max(hi, double(a));
        }
        // The bin's nominal extent (appendix C.1) in action units.
        double nlo = j / 5.0, nhi = (j + w / 2) / 5.0;
        if (m == Move::back) {
          nlo = (j + 1 - w / 2) / 5.0;
          nhi = (j + 1) / 5.0;
        } else if (m == Move::none) {
          nlo = (j + w / 2) / 5.0;
          nhi = (j + 1 - w / 2) / 5.0;
        }
        const double width = nhi - nlo;
        CHECK(lo >= nlo - 1e-6);
        CHECK(hi <= nhi + 1e-6);
        CHECK(lo < nlo + 0.01 * width);
        CHECK(hi > nhi - 0.01 * width);
      }
  }
}

TEST_CASE("with w = 1 the gap is empty and a NaN action does nothing") {
  Maze env(Maze::transfer_task("sparse-2"), {.w = 1.0, .otherwise = apes::CorridorOtherwise::stay});
  CHECK(env.bin(0.5f) == Maze::Bin{2, Move::deeper});  // the bins touch at u = 1/2: deeper
  CHECK(env.bin(0.51f) == Maze::Bin{2, Move::back});
  apes::Rng rng(0);
  env.reset(rng);
  env.step(deeper(1));
  const auto s = env.step({std::numeric_limits<Real>::quiet_NaN()});
  CHECK(s.observation[1] == 1.0f);
  CHECK(env.bin(std::numeric_limits<Real>::quiet_NaN()).move == Move::none);
}

// --- the literal reading of "0, otherwise" (CorridorOtherwise::hallway) ----------------------
namespace {
constexpr apes::CorridorMazeConfig kHallway{.otherwise = apes::CorridorOtherwise::hallway};

// The expert's return on a transfer task under the literal reading (it never leaves its bin).
constexpr double expert_return_literal(std::string_view task, std::uint64_t seed) {
  Maze env(Maze::transfer_task(task), kHallway);
  apes::Rng rng(seed);
  env.reset(rng);
  double ret = 0;
  for (bool done = false; !done;) {
    const auto r = env.step(env.expert_action(rng));
    ret += r.reward;
    done = r.terminated || r.truncated;
  }
  return ret;
}
}  // namespace
static_assert(expert_return_literal("semi-sparse-4", 7) == 8.0 &&
                  expert_return_literal("sparse-2", 7) == 1.0,
              "the expert earns the same under the literal reading");

TEST_CASE("literal reading: the gap or another corridor's bin sends the agent to the hallway") {
  apes::Rng rng(0);
  for (bool other_corridor : {false, true}) {
    Maze env(Maze::make_task({0, 1}, apes::CorridorReward::semi_sparse, 100), kHallway);
    env.reset(rng);
    for (int i = 0; i < 3; ++i) env.step(deeper(2));
    CHECK(env.step(back(2)).observation[2] == 2.0f);  // its own bins act as before
    CHECK(env.step(deeper(2)).observation[2] == 3.0f);
    const auto s = env.step(other_corridor ? deeper(4) : gap(2));
    CHECK(s.observation == Maze::Observation{});
    CHECK(env.in_hallway());
    CHECK(s.reward == 0.0);
  }
  // In the hallway nothing changes: a back bin or a gap stays there, as under our reading.
  Maze env(Maze::make_task({0, 1}, apes::CorridorReward::semi_sparse, 100), kHallway);
  env.reset(rng);
  CHECK(env.step(gap(1)).observation == Maze::Observation{});
  CHECK(env.step(back(3)).observation == Maze::Observation{});
  // The wall at l still holds: deeper at the end stays at the end.
  for (int i = 0; i < 8; ++i) env.step(deeper(0));
  CHECK(env.depth() == Maze::length);
  // A NaN action does nothing under either reading.
  CHECK(env.step({std::numeric_limits<Real>::quiet_NaN()}).observation[0] == Real(Maze::length));
  CHECK(env.config() == kHallway);
  CHECK(Maze(Maze::source_tasks()[0], kStay).config() == kStay);
  CHECK(Maze().config() == kHallway);  // the default
}

TEST_CASE("literal reading: a return to the hallway after the corridor's end is its full cycle") {
  apes::Rng rng(0);
  Maze env(Maze::transfer_task("semi-sparse-4"), kHallway);
  env.reset(rng);
  double ret = 0;
  for (std::size_t i = 0; i < Maze::length; ++i) ret += env.step(deeper(0)).reward;
  CHECK(ret == 1.0);                         // the half cycle of corridor 0
  CHECK(env.step(deeper(3)).reward == 1.0);  // back in the hallway at once: full cycle
  CHECK(env.progress() == 1);
  // Before the end, the same slip only loses the way down.
  for (std::size_t i = 0; i + 1 < Maze::length; ++i) env.step(deeper(1));
  CHECK(env.step(gap(1)).reward == 0.0);
  CHECK(env.progress() == 1);
  CHECK(!env.half_cycle_done());
}

TEST_CASE(
    "uniform random actions reach a corridor's end far less often under the literal reading") {
  // 20,000 episodes of sparse-2's 30 steps: the share that ever reaches depth l.
  auto reached_end = [](apes::CorridorMazeConfig config) {
    Maze env(Maze::transfer_task("sparse-2"), config);
    apes::Rng rng(11);
    int reached = 0;
    for (int e = 0; e < 20000; ++e) {
      env.reset(rng);
      bool end = false;
      for (bool done = false; !done;) {
        const auto r = env.step({Real(rng.uniform())});
        end = end || env.depth() == Maze::length;
        done = r.terminated || r.truncated;
      }
      reached += end;
    }
    return reached / 20000.0;
  };
  const double stay = reached_end(kStay);
  const double hallway = reached_end(kHallway);
  INFO("stay " << stay << ", hallway " << hallway);
  CHECK(stay > 0.0);
  CHECK(hallway < 0.01 * stay);
}
