// examples/custom_env.cpp: writing your own environment for apes.
//
// An environment is a plain value type that models the concepts in apes/env/concepts.hpp; no
// base class, no registration. Once it satisfies apes::Environment (and, for stage 1 of the
// paper, apes::ExpertEnvironment and apes::TaskEnvironment), every apes algorithm accepts it
// unchanged: they read sizes, the action box, the proprioceptive mask and the task features
// through the concepts only. This example defines Reach, a point mass on a line that must stop
// on a goal, and runs it through the toolkit's own helpers: apes::rollout, apes::evaluate,
// apes::VectorEnv and apes::History.
//
// Build: cmake --build build --target custom_env && ./build/examples/custom_env
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "apes/core.hpp"
#include "apes/env.hpp"

namespace {

using apes::Real;

/// A point mass on [-1, 1] pushed by an acceleration a in [-1, 1]; the task is a goal
/// position. Reward +1 (and the episode terminates) when it rests within 0.05 of the goal.
class Reach {
 public:
  // --- apes::Environment -------------------------------------------------------------------
  // Sizes are compile-time constants, so observations and actions are fixed-size arrays and a
  // step allocates nothing.
  static constexpr std::size_t obs_dim = 3;     // position x, velocity v, goal g
  static constexpr std::size_t action_dim = 1;  // acceleration
  using Observation = std::array<Real, obs_dim>;
  using Action = std::array<Real, action_dim>;
  // The action box. Policies squash their output into it (tanh), random exploration draws in it.
  static constexpr Action action_low{-1};
  static constexpr Action action_high{1};
  // x and v describe the agent itself; the goal is task information (exteroceptive). Modules
  // that are reused on new tasks (the prior, the low level) see only the proprioceptive
  // dimensions: they cannot latch on to a goal they will not see again (appendix D.1).
  static constexpr std::array<bool, obs_dim> proprioceptive{true, true, false};

  static constexpr double dt = 0.1;
  static constexpr std::size_t episode_steps = 50;

  // --- apes::TaskEnvironment ---------------------------------------------------------------
  // A task is any value type. The one-hot k (task_dim entries) is what pi^H and the critic see.
  struct Task {
    std::string_view name;
    double goal = 0;
    std::size_t id = 0;  // position of the one-hot
  };
  static constexpr std::size_t task_dim = 4;

  /// p_source(K): the tasks the expert demonstrates in stage 1.
  static constexpr std::array<Task, 2> source_tasks() {
    return {Task{"left", -0.5, 0}, Task{"right", 0.5, 1}};
  }
  /// p_trans(K): the tasks of stage 2, by name.
  static constexpr std::array<std::string_view, 2> transfer_task_names() {
    return {"far-left", "far-right"};
  }
  static Task transfer_task(std::string_view name) {
    if (name == "far-left") return {"far-left", -0.9, 2};
    if (name == "far-right") return {"far-right", 0.9, 3};
    // Unknown names are an apes::Error that lists the valid ones.
    throw apes::Error(
        "unknown Reach task '" + std::string(name) + "'; valid transfer tasks: far-left, far-right",
        "Reach::transfer_task");
  }
  void set_task(const Task& task) { task_ = task; }
  const Task& task() const { return task_; }
  std::array<Real, task_dim> task_one_hot() const {
    std::array<Real, task_dim> k{};
    k[task_.id] = 1;
    return k;
  }

  // --- the episode -------------------------------------------------------------------------
  /// Starts an episode. Randomness comes only from the caller's Rng (no global state), so runs
  /// are reproducible; an environment that needs noise inside step() can keep a child
  /// generator: noise_ = rng.split().
  Observation reset(apes::Rng& rng) {
    x_ = rng.uniform(-0.1, 0.1);
    v_ = 0;
    t_ = 0;
    success_ = false;
    return observation();
  }

  apes::StepResult<obs_dim> step(const Action& action) {
    const double a = clip(static_cast<double>(action[0]), -1, 1);
    v_ = clip(v_ + 2.0 * a * dt, -1, 1);
    x_ = clip(x_ + v_ * dt, -1, 1);
    ++t_;
    success_ = std::abs(x_ - task_.goal) < 0.05 && std::abs(v_) < 0.1;
    apes::StepResult<obs_dim> r;
    r.observation = observation();
    r.reward = success_ ? 1.0f : 0.0f;
    r.terminated = success_;            // a terminal state: nothing to bootstrap
    r.truncated = t_ >= episode_steps;  // the time limit: bootstrap from here
    return r;
  }

  std::size_t horizon() const { return episode_steps; }

  // --- apes::ExpertEnvironment and apes::HasSuccess ----------------------------------------
  /// A noisy PD controller towards the goal (stage 1 clones it). const: it only reads.
  Action expert_action(apes::Rng& rng) const {
    const double a = 4.0 * (task_.goal - x_) - 3.0 * v_ + rng.uniform(-0.1, 0.1);
    return {static_cast<Real>(clip(a, -1, 1))};
  }
  bool success() const { return success_; }

 private:
  static double clip(double x, double lo, double hi) { return x < lo ? lo : x > hi ? hi : x; }
  Observation observation() const {
    return {static_cast<Real>(x_), static_cast<Real>(v_), static_cast<Real>(task_.goal)};
  }

  Task task_ = source_tasks()[0];
  double x_ = 0, v_ = 0;
  std::size_t t_ = 0;
  bool success_ = false;
};

// The concepts check everything at compile time; a missing member is reported by name
// (e.g. "the required expression 'env.reset(rng)' is invalid").
static_assert(apes::Environment<Reach>);
static_assert(apes::ExpertEnvironment<Reach>);
static_assert(apes::TaskEnvironment<Reach>);
static_assert(apes::HasSuccess<Reach>);
static_assert(apes::proprioceptive_count_v<Reach> == 2);

void report(const char* what, const apes::ReturnStats& s) {
  std::printf("  %-22s return %6.3f +- %5.3f   success %5.1f %%   length %5.1f\n", what, s.mean(),
              s.stddev(), 100 * s.success_rate(), s.mean_length());
}

}  // namespace

int main() {
  apes::Rng rng(2023);
  Reach env;

  // 1. One episode through the generic rollout helper, watching every transition.
  env.set_task(Reach::source_tasks()[1]);
  int shown = 0;
  const apes::RolloutResult one = apes::rollout(
      env, apes::expert_policy(env), rng,
      [&](const Reach::Observation& s, const Reach::Action& a, const apes::StepResult<3>& r) {
        if (shown++ < 3)
          std::printf("  s = (%+.3f, %+.3f, %+.3f)  a = %+.3f  r = %.0f\n", s[0], s[1], s[2], a[0],
                      r.reward);
      });
  std::printf("one expert episode on 'right': return %.0f, %zu steps, success %s\n\n", one.ret,
              one.length, one.success ? "yes" : "no");

  // 2. The expert and a uniform random policy on every task (apes::evaluate).
  std::printf("100 episodes per task:\n");
  for (const Reach::Task& task : Reach::source_tasks()) {
    env.set_task(task);
    report((std::string("expert / ") + std::string(task.name)).c_str(),
           apes::evaluate(env, apes::expert_policy(env), rng, 100));
  }
  for (std::string_view name : Reach::transfer_task_names()) {
    env.set_task(Reach::transfer_task(name));
    report((std::string("expert / ") + std::string(name)).c_str(),
           apes::evaluate(env, apes::expert_policy(env), rng, 100));
    report((std::string("random / ") + std::string(name)).c_str(),
           apes::evaluate(env, apes::uniform_policy<Reach>(), rng, 100));
  }

  // 3. A batch of 8 environments stepped together, each with its own stream Rng(seed, i).
  apes::VectorEnv<Reach> batch(8, /*seed=*/7, env);
  batch.reset();
  std::vector<Reach::Action> actions(batch.size());
  while (!batch.all_done()) {
    batch.expert_actions(actions);
    batch.step(actions);
  }
  std::printf("\nvector of 8 on 'far-right': episode lengths");
  for (std::size_t i = 0; i < batch.size(); ++i) std::printf(" %zu", batch.episode_length(i));
  std::printf("\n");

  // 4. The history x_{t-3:t} a reused module would see: proprioceptive dimensions only (no
  //    goal), the last 3 actions with their validity flags, oldest first.
  using H = apes::History<Reach, 3>;
  constexpr auto layout = H::layout<apes::HistoryView::proprioceptive>();
  H history(env.reset(rng));
  for (int t = 0; t < 4; ++t) {
    const Reach::Action a = env.expert_action(rng);
    history.push(a, env.step(a).observation);
  }
  const auto x = history.get<apes::HistoryView::proprioceptive>();
  std::printf("\nproprioceptive history H3 after 4 steps (%zu values):\n", x.size());
  for (std::size_t i = 0; i < x.size(); ++i)
    std::printf("  %-10s %+.3f\n", apes::to_string(layout[i]).c_str(), x[i]);
  return 0;
}
