#include <array>
#include <catch2/catch.hpp>
#include <string_view>
#include <vector>

#include "apes/env.hpp"

namespace {
using apes::Real;
using apes::Rng;

// A minimal model of every concept; the types below each break one requirement.
struct Good {
  static constexpr std::size_t obs_dim = 3;
  static constexpr std::size_t action_dim = 2;
  using Observation = std::array<Real, obs_dim>;
  using Action = std::array<Real, action_dim>;
  static constexpr Action action_low{-1, -1};
  static constexpr Action action_high{1, 1};
  static constexpr std::array<bool, obs_dim> proprioceptive{true, false, true};
  Observation reset(Rng&) { return {}; }
  apes::StepResult<obs_dim> step(const Action&) { return {}; }
  std::size_t horizon() const { return 10; }
  Action expert_action(Rng&) const { return {}; }
  bool success() const { return true; }

  struct Task {
    int id = 0;
  };
  static constexpr std::size_t task_dim = 2;
  std::array<Real, task_dim> task_one_hot() const { return {1, 0}; }
  Task task() const { return task_; }
  void set_task(const Task& t) { task_ = t; }
  static std::array<Task, 2> source_tasks() { return {Task{0}, Task{1}}; }
  static std::array<std::string_view, 1> transfer_task_names() { return {"far"}; }
  static Task transfer_task(std::string_view) { return Task{1}; }
  Task task_{};
};

#define APES_ENV_BASICS                                  \
  static constexpr std::size_t action_dim = 1;           \
  using Action = std::array<Real, action_dim>;           \
  static constexpr Action action_low{0}, action_high{1}; \
  std::size_t horizon() const { return 5; }

struct NoReset {
  static constexpr std::size_t obs_dim = 2;
  using Observation = std::array<Real, obs_dim>;
  static constexpr std::array<bool, obs_dim> proprioceptive{true, true};
  APES_ENV_BASICS
  apes::StepResult<obs_dim> step(const Action&) { return {}; }
};

struct NoStep {
  static constexpr std::size_t obs_dim = 2;
  using Observation = std::array<Real, obs_dim>;
  static constexpr std::array<bool, obs_dim> proprioceptive{true, true};
  APES_ENV_BASICS
  Observation reset(Rng&) { return {}; }
};

struct StepReturnsTuple {  // step must return apes::StepResult<obs_dim>
  static constexpr std::size_t obs_dim = 2;
  using Observation = std::array<Real, obs_dim>;
  static constexpr std::array<bool, obs_dim> proprioceptive{true, true};
  APES_ENV_BASICS
  Observation reset(Rng&) { return {}; }
  std::pair<Observation, Real> step(const Action&) { return {}; }
};

struct VectorObservation {  // observations must be fixed-size arrays (a step allocates nothing)
  static constexpr std::size_t obs_dim = 2;
  using Observation = std::vector<Real>;
  static constexpr std::array<bool, obs_dim> proprioceptive{true, true};
  APES_ENV_BASICS
  Observation reset(Rng&) { return {}; }
  apes::StepResult<obs_dim> step(const Action&) { return {}; }
};

struct RuntimeSize {  // obs_dim must be a compile-time constant
  static inline std::size_t obs_dim = 2;
  using Observation = std::array<Real, 2>;
  static constexpr std::array<bool, 2> proprioceptive{true, true};
  APES_ENV_BASICS
  Observation reset(Rng&) { return {}; }
  apes::StepResult<2> step(const Action&) { return {}; }
};

struct NoProprioceptiveMask {
  static constexpr std::size_t obs_dim = 2;
  using Observation = std::array<Real, obs_dim>;
  APES_ENV_BASICS
  Observation reset(Rng&) { return {}; }
  apes::StepResult<obs_dim> step(const Action&) { return {}; }
};

struct MaskOfWrongSize {
  static constexpr std::size_t obs_dim = 2;
  using Observation = std::array<Real, obs_dim>;
  static constexpr std::array<bool, 3> proprioceptive{true, true, true};
  APES_ENV_BASICS
  Observation reset(Rng&) { return {}; }
  apes::StepResult<obs_dim> step(const Action&) { return {}; }
};

struct NoHorizon {
  static constexpr std::size_t obs_dim = 2;
  static constexpr std::size_t action_dim = 1;
  using Observation = std::array<Real, obs_dim>;
  using Action = std::array<Real, action_dim>;
  static constexpr Action action_low{0}, action_high{1};
  static constexpr std::array<bool, obs_dim> proprioceptive{true, true};
  Observation reset(Rng&) { return {}; }
  apes::StepResult<obs_dim> step(const Action&) { return {}; }
};

struct NoActionBox {
  static constexpr std::size_t obs_dim = 2;
  static constexpr std::size_t action_dim = 1;
  using Observation = std::array<Real, obs_dim>;
  using Action = std::array<Real, action_dim>;
  static constexpr std::array<bool, obs_dim> proprioceptive{true, true};
  Observation reset(Rng&) { return {}; }
  apes::StepResult<obs_dim> step(const Action&) { return {}; }
  std::size_t horizon() const { return 5; }
};

struct ZeroActions {
  static constexpr std::size_t obs_dim = 2;
  static constexpr std::size_t action_dim = 0;
  using Observation = std::array<Real, obs_dim>;
  using Action = std::array<Real, action_dim>;
  static constexpr Action action_low{}, action_high{};
  static constexpr std::array<bool, obs_dim> proprioceptive{true, true};
  Observation reset(Rng&) { return {}; }
  apes::StepResult<obs_dim> step(const Action&) { return {}; }
  std::size_t horizon() const { return 5; }
};

struct MutatingExpert {  // expert_action must be const: it reads the state, never changes it
  static constexpr std::size_t obs_dim = 2;
  using Observation = std::array<Real, obs_dim>;
  static constexpr std::array<bool, obs_dim> proprioceptive{true, true};
  APES_ENV_BASICS
  Observation reset(Rng&) { return {}; }
  apes::StepResult<obs_dim> step(const Action&) { return {}; }
  Action expert_action(Rng&) { return {}; }
};

struct TaskWithoutNames {  // a TaskEnvironment must name its transfer tasks
  static constexpr std::size_t obs_dim = 2;
  using Observation = std::array<Real, obs_dim>;
  static constexpr std::array<bool, obs_dim> proprioceptive{true, true};
  APES_ENV_BASICS
  Observation reset(Rng&) { return {}; }
  apes::StepResult<obs_dim> step(const Action&) { return {}; }
  struct Task {};
  static constexpr std::size_t task_dim = 1;
  std::array<Real, 1> task_one_hot() const { return {1}; }
  Task task() const { return {}; }
  void set_task(const Task&) {}
  static std::array<Task, 1> source_tasks() { return {}; }
};
#undef APES_ENV_BASICS
}  // namespace

// The positive cases.
static_assert(apes::Environment<Good>);
static_assert(apes::ExpertEnvironment<Good>);
static_assert(apes::TaskEnvironment<Good>);
static_assert(apes::HasSuccess<Good>);
static_assert(apes::Environment<apes::CorridorMaze<>>);
static_assert(apes::ExpertEnvironment<apes::CorridorMaze<>>);
static_assert(apes::TaskEnvironment<apes::CorridorMaze<>>);
static_assert(apes::Environment<apes::CorridorMaze<7, 3>>);
static_assert(apes::ExpertEnvironment<apes::Pendulum>);
static_assert(!apes::TaskEnvironment<apes::Pendulum>);
static_assert(!apes::HasSuccess<apes::Pendulum>);

// Each missing requirement is caught.
static_assert(!apes::Environment<NoReset>, "reset(Rng&) is required");
static_assert(!apes::Environment<NoStep>, "step(action) is required");
static_assert(!apes::Environment<StepReturnsTuple>, "step returns apes::StepResult<obs_dim>");
static_assert(!apes::Environment<VectorObservation>, "observations are std::array<Real, N>");
static_assert(!apes::Environment<RuntimeSize>, "obs_dim is a compile-time constant");
static_assert(!apes::Environment<NoProprioceptiveMask>, "the proprioceptive mask is required");
static_assert(!apes::Environment<MaskOfWrongSize>, "the mask has obs_dim entries");
static_assert(!apes::Environment<NoHorizon>, "horizon() is required");
static_assert(!apes::Environment<NoActionBox>, "action_low / action_high are required");
static_assert(!apes::Environment<ZeroActions>, "action_dim > 0");
static_assert(!apes::Environment<int>);
static_assert(apes::Environment<MutatingExpert> && !apes::ExpertEnvironment<MutatingExpert>,
              "expert_action must be callable on a const environment");
static_assert(!apes::ExpertEnvironment<NoStep>);
static_assert(apes::Environment<TaskWithoutNames> && !apes::TaskEnvironment<TaskWithoutNames>);
static_assert(!apes::TaskEnvironment<MutatingExpert>);

// Traits.
static_assert(apes::task_dim_v<Good> == 2);
static_assert(apes::task_dim_v<apes::Pendulum> == 0);
static_assert(apes::task_dim_v<apes::CorridorMaze<>> == 22);
static_assert(apes::proprioceptive_count_v<Good> == 2);
static_assert(apes::proprioceptive_indices<Good>() == std::array<std::size_t, 2>{0, 2});
static_assert(apes::proprioceptive_count_v<apes::CorridorMaze<>> == 5);

TEST_CASE("task features and success fall back for environments without them") {
  Good g;
  apes::Pendulum p;
  const auto kg = apes::task_features(g);
  const auto kp = apes::task_features(p);
  CHECK(kg.size() == 2);
  CHECK(kg[0] == 1);
  CHECK(kp.size() == 0);
  CHECK(apes::success_of(g));
  CHECK_FALSE(apes::success_of(p));
}

TEST_CASE("a step result is done when terminated or truncated") {
  apes::StepResult<2> s;
  CHECK_FALSE(s.done());
  s.truncated = true;
  CHECK(s.done());
  s.truncated = false;
  s.terminated = true;
  CHECK(s.done());
}
