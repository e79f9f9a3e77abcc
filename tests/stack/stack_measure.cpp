// Measures the Stack expert: success rate and env steps per second over seeded episodes.
//   apes_stack_measure [episodes] [noise] [blocks-4 | source | all] [over-pad tolerance, m]
//                      [finger speed, m/s]
// Prints one line per task and a JSON summary line.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "apes/stack.hpp"

int main(int argc, char** argv) {
  using apes::stack::Stack;
  const int episodes = argc > 1 ? std::atoi(argv[1]) : 50;
  apes::stack::StackConfig config;
  if (argc > 2) config.expert_noise = std::atof(argv[2]);
  const std::string which = argc > 3 ? argv[3] : "all";
  if (argc > 4) config.over_pad_tolerance = std::atof(argv[4]);
  if (argc > 5) config.finger_speed = std::atof(argv[5]);
  std::vector<Stack::Task> tasks;
  if (which == "all" || which == "blocks-4") tasks.push_back(Stack::transfer_task("blocks-4"));
  if (which == "all" || which == "source")
    for (const auto& t : Stack::source_tasks()) tasks.push_back(t);
  for (const auto& task : tasks) {
    Stack env(task, config);
    int ok = 0;
    long steps = 0;
    double ret = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (int e = 0; e < episodes; ++e) {
      apes::Rng rng(1000 + static_cast<std::uint64_t>(e));
      env.reset(rng);
      for (;;) {
        const auto r = env.step(env.expert_action(rng));
        ++steps;
        ret += r.reward;
        if (r.done()) break;
      }
      ok += env.success() ? 1 : 0;
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf(
        "{\"task\": \"%s\", \"episodes\": %d, \"noise\": %.3f, \"success\": %.3f, "
        "\"mean_return\": %.3f, \"steps\": %ld, \"steps_per_s\": %.0f}\n",
        Stack::task_name(task).c_str(), episodes, config.expert_noise,
        static_cast<double>(ok) / episodes, ret / episodes, steps, steps / s);
  }
}
