// examples/custom_env.cpp: writing your own environment for apes.
//
// An environment is a plain value type that models the concepts in apes/env/concepts.hpp; no
// base class, no registration. Once it satisfies apes::Environment (and, for stage 1 of the
// paper, apes::ExpertEnvironment and apes::TaskEnvironment), every apes algorithm accepts it
// unchanged: they read sizes, the action box, the proprioceptive mask and the task features
// through the concepts only. This example's environment is Reach (examples/reach.hpp), a point
// mass on a line that must stop on a goal; it runs Reach through the toolkit's own helpers:
// apes::rollout, apes::evaluate, apes::VectorEnv and apes::History. Both stages of the paper on
// it: examples/own_env_both_stages.cpp.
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
#include "reach.hpp"

namespace {

using reach::Reach;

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
