#include <array>
#include <catch2/catch.hpp>
#include <vector>

#include "apes/env.hpp"

namespace {
using apes::HistoryView;
using apes::InputDim;
using apes::InputPart;
using apes::Real;
using Maze = apes::CorridorMaze<>;

// A task-conditioned environment with one exteroceptive dimension: obs = (x, v, goal), where
// the goal is task information, so it is not proprioceptive.
struct Reach {
  static constexpr std::size_t obs_dim = 3;
  static constexpr std::size_t action_dim = 2;
  using Observation = std::array<Real, obs_dim>;
  using Action = std::array<Real, action_dim>;
  static constexpr Action action_low{-1, -1}, action_high{1, 1};
  static constexpr std::array<bool, obs_dim> proprioceptive{true, true, false};
  struct Task {
    int id = 0;
  };
  static constexpr std::size_t task_dim = 2;
  Observation reset(apes::Rng&) { return {0, 0, 0.5f}; }
  apes::StepResult<obs_dim> step(const Action&) { return {}; }
  std::size_t horizon() const { return 10; }
  std::array<Real, task_dim> task_one_hot() const { return {0, 1}; }
  Task task() const { return {}; }
  void set_task(const Task&) {}
  static std::array<Task, 1> source_tasks() { return {}; }
  static std::array<std::string_view, 1> transfer_task_names() { return {"far"}; }
  static Task transfer_task(std::string_view) { return {}; }
};
static_assert(apes::TaskEnvironment<Reach>);

constexpr InputDim obs(int i, int lag) {
  return {InputPart::observation, static_cast<std::uint16_t>(i), static_cast<std::uint16_t>(lag)};
}
constexpr InputDim act(int i, int lag) {
  return {InputPart::action, static_cast<std::uint16_t>(i), static_cast<std::uint16_t>(lag)};
}
constexpr InputDim valid(int lag) { return {InputPart::valid, 0, static_cast<std::uint16_t>(lag)}; }
}  // namespace

// H1 on CorridorMaze: s_t (5 values), a_{t-1} (1) and its validity flag.
static_assert(apes::History<Maze, 1>::size<HistoryView::full> == 7);
static_assert(apes::History<Maze, 20>::size<HistoryView::full> == 140);
static_assert(apes::History<Maze, 20>::size<HistoryView::with_task> == 162);
static_assert(apes::History<Reach, 4>::size<HistoryView::proprioceptive> == 4 * (2 + 2 + 1));

TEST_CASE("the history layout names observation, action and flag dimensions with their lags") {
  using H = apes::History<Maze, 2>;
  constexpr auto L = H::layout<HistoryView::full>();
  static_assert(L.size() == 14);
  // Oldest block first: s_{t-1}, a_{t-2}, valid_{t-2}; then s_t, a_{t-1}, valid_{t-1}.
  for (int i = 0; i < 5; ++i) CHECK(L[i] == obs(i, 1));
  CHECK(L[5] == act(0, 2));
  CHECK(L[6] == valid(2));
  for (int i = 0; i < 5; ++i) CHECK(L[7 + i] == obs(i, 0));
  CHECK(L[12] == act(0, 1));
  CHECK(L[13] == valid(1));
  CHECK(apes::to_string(L[2]) == "s2@t-1");
  CHECK(apes::to_string(L[12]) == "a0@t-1");
  CHECK(apes::to_string(L[13]) == "valid@t-1");
  CHECK(apes::to_string(L[7]) == "s0@t");
  constexpr auto LT = H::layout<HistoryView::with_task>();
  CHECK(LT[14] == InputDim{InputPart::task, 0, 0});
  CHECK(LT[35] == InputDim{InputPart::task, 21, 0});
  CHECK(apes::to_string(LT[35]) == "k21");
}

TEST_CASE("the proprioceptive layout drops exteroceptive observation dimensions") {
  using H = apes::History<Reach, 2>;
  constexpr auto P = H::layout<HistoryView::proprioceptive>();
  static_assert(P.size() == 10);
  const std::array<InputDim, 10> expected{obs(0, 1), obs(1, 1), act(0, 2), act(1, 2), valid(2),
                                          obs(0, 0), obs(1, 0), act(0, 1), act(1, 1), valid(1)};
  CHECK(P == expected);
  constexpr auto F = H::layout<HistoryView::full>();
  CHECK(F[2] == obs(2, 1));  // the goal, present in the full view only
}

TEST_CASE("a hand-worked CorridorMaze episode tiles as appendix D.1 with flagged padding") {
  // s0 = hallway; a0 = 0.05 (deeper, corridor 0) -> s1 = (1,0,0,0,0);
  // a1 = 0.1 (the gap of corridor 0) -> s2 = s1 (the "stay" reading); a2 = 0.19 (back) -> s3 =
  // hallway.
  Maze env(Maze::transfer_task("semi-sparse-4"), {.otherwise = apes::CorridorOtherwise::stay});
  apes::Rng rng(0);
  std::vector<Maze::Observation> s{env.reset(rng)};
  const std::vector<Maze::Action> a{{0.05f}, {0.1f}, {0.19f}};
  for (const auto& x : a) s.push_back(env.step(x).observation);
  REQUIRE(s[1] == Maze::Observation{1, 0, 0, 0, 0});
  REQUIRE(s[2] == Maze::Observation{1, 0, 0, 0, 0});
  REQUIRE(s[3] == Maze::Observation{0, 0, 0, 0, 0});

  using H = apes::History<Maze, 2>;
  using Row = std::array<Real, 14>;
  const std::array<Row, 4> expected{{
      // t = 0: a padding block, then s0 with a padded action (flag 0)
      {0, 0, 0, 0, 0, 0, 0, /**/ 0, 0, 0, 0, 0, 0, 0},
      // t = 1: s0 with padded action, then s1 with a0 (flag 1)
      {0, 0, 0, 0, 0, 0, 0, /**/ 1, 0, 0, 0, 0, 0.05f, 1},
      // t = 2: s1 with a0, then s2 with a1
      {1, 0, 0, 0, 0, 0.05f, 1, /**/ 1, 0, 0, 0, 0, 0.1f, 1},
      // t = 3: s2 with a1, then s3 with a2
      {1, 0, 0, 0, 0, 0.1f, 1, /**/ 0, 0, 0, 0, 0, 0.19f, 1},
  }};

  // Per step.
  H h(s[0]);
  CHECK(h.get<HistoryView::full>() == expected[0]);
  for (std::size_t t = 1; t < 4; ++t) {
    h.push(a[t - 1], s[t]);
    CHECK(h.get<HistoryView::full>() == expected[t]);
    const auto v = h.values();
    CHECK(std::equal(v.begin(), v.end(), expected[t].begin()));
  }
  // t = 0 and t = 3 both sit in the hallway; only the flag tells the padded step apart.
  CHECK(expected[0][6] != expected[3][6]);

  // Whole episode into matrix rows (starting at row 1 of a larger matrix).
  apes::MatrixR m = apes::MatrixR::Constant(6, 14, -7.0f);
  H::write_episode<HistoryView::full>(s, a, m, 1);
  for (int c = 0; c < 14; ++c) {
    CHECK(m(0, c) == -7.0f);
    CHECK(m(5, c) == -7.0f);
  }
  for (std::size_t t = 0; t < 4; ++t)
    for (std::size_t c = 0; c < 14; ++c) CHECK(m(t + 1, c) == expected[t][c]);

  // H1 is s_t, a_{t-1} and the flag.
  using H1 = apes::History<Maze, 1>;
  apes::MatrixR m1(4, 7);
  H1::write_episode<HistoryView::full>(s, a, m1, 0);
  CHECK(m1(0, 5) == 0.0f);
  CHECK(m1(0, 6) == 0.0f);
  CHECK(m1(2, 0) == 1.0f);
  CHECK(m1(2, 5) == 0.1f);
  CHECK(m1(2, 6) == 1.0f);
}

TEST_CASE("the task view appends the one-hot after the history") {
  Maze env(Maze::source_tasks()[3]);
  apes::Rng rng(0);
  using H = apes::History<Maze, 3>;
  H h(env.reset(rng));
  const Maze::Action a{0.3f};
  h.push(a, env.step(a).observation);
  const auto x = h.get<HistoryView::with_task>(env.task_one_hot());
  REQUIRE(x.size() == 21 + 22);
  const auto full = h.get<HistoryView::full>();
  for (std::size_t i = 0; i < 21; ++i) CHECK(x[i] == full[i]);
  for (std::size_t i = 0; i < 22; ++i) CHECK(x[21 + i] == (i == 3 ? 1.0f : 0.0f));
}

TEST_CASE("per-step and whole-episode tiling agree on every view") {
  Reach env;
  apes::Rng rng(1);
  using H = apes::History<Reach, 3>;
  std::vector<Reach::Observation> s{{0.1f, 0.2f, 0.9f}};
  std::vector<Reach::Action> a;
  H h(s[0]);
  constexpr auto kP = H::size<HistoryView::proprioceptive>;
  constexpr auto kT = H::size<HistoryView::with_task>;
  std::vector<std::array<Real, kP>> per_step_p{h.get<HistoryView::proprioceptive>()};
  std::vector<std::array<Real, kT>> per_step_t{h.get<HistoryView::with_task>(env.task_one_hot())};
  for (int t = 1; t < 7; ++t) {
    const Reach::Action act{Real(rng.uniform(-1, 1)), Real(rng.uniform(-1, 1))};
    const Reach::Observation o{Real(rng.uniform()), Real(rng.uniform()), Real(rng.uniform())};
    a.push_back(act);
    s.push_back(o);
    h.push(act, o);
    per_step_p.push_back(h.get<HistoryView::proprioceptive>());
    per_step_t.push_back(h.get<HistoryView::with_task>(env.task_one_hot()));
  }
  apes::MatrixR mp(7, kP), mt(7, kT);
  H::write_episode<HistoryView::proprioceptive>(s, a, mp, 0);
  H::write_episode<HistoryView::with_task>(s, a, mt, 0, env.task_one_hot());
  for (std::size_t t = 0; t < 7; ++t) {
    for (std::size_t c = 0; c < kP; ++c) CHECK(mp(t, c) == per_step_p[t][c]);
    for (std::size_t c = 0; c < kT; ++c) CHECK(mt(t, c) == per_step_t[t][c]);
  }
  // The proprioceptive view of the newest block: x, v of s_6, then a_5 and its flag.
  CHECK(mp(6, kP - 5) == s[6][0]);
  CHECK(mp(6, kP - 4) == s[6][1]);
  CHECK(mp(6, kP - 3) == a[5][0]);
  CHECK(mp(6, kP - 2) == a[5][1]);
  CHECK(mp(6, kP - 1) == 1.0f);
}

TEST_CASE("writing an episode checks the matrix shape") {
  using H = apes::History<Maze, 2>;
  std::vector<Maze::Observation> s(3);
  std::vector<Maze::Action> a(2);
  apes::MatrixR wrong_cols(3, 13), too_few_rows(2, 14), ok(3, 14);
  CHECK_THROWS_AS(H::write_episode<HistoryView::full>(s, a, wrong_cols, 0), apes::Error);
  CHECK_THROWS_AS(H::write_episode<HistoryView::full>(s, a, too_few_rows, 0), apes::Error);
  CHECK_THROWS_AS(H::write_episode<HistoryView::full>(s, std::vector<Maze::Action>(1), ok, 0),
                  apes::Error);
  CHECK_NOTHROW(H::write_episode<HistoryView::full>(s, a, ok, 0));
}

TEST_CASE("a history can run inside a constant expression") {
  constexpr auto x = [] {
    apes::History<Maze, 2> h(Maze::Observation{});
    h.push({0.5f}, Maze::Observation{0, 0, 1, 0, 0});
    h.push({0.7f}, Maze::Observation{0, 0, 2, 0, 0});
    return h.get<HistoryView::full>();
  }();
  static_assert(x[2] == 1 && x[5] == 0.5f && x[6] == 1 && x[9] == 2 && x[12] == 0.7f);
  CHECK(x[13] == 1.0f);
}
