// Measures the Stack expert: success rate and env steps per second over seeded episodes.
//   apes_stack_measure [episodes] [noise] [blocks-4 | source | all] [over-pad tolerance, m]
//                      [finger speed, m/s; 0 keeps the default] [events | -] [expert gain]
// Prints one JSON line per task, with the failed episodes counted by cause (failure.hpp); with
// "events", also every failed episode's adverse events (step, expert segment, block, where).
#include <array>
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
  if (argc > 5 && std::atof(argv[5]) > 0) config.finger_speed = std::atof(argv[5]);
  const bool events = argc > 6 && std::string(argv[6]) == "events";
  if (argc > 7) config.expert_gain = std::atof(argv[7]);
  std::vector<Stack::Task> tasks;
  if (which == "all" || which == "blocks-4") tasks.push_back(Stack::transfer_task("blocks-4"));
  if (which == "all" || which == "source")
    for (const auto& t : Stack::source_tasks()) tasks.push_back(t);
  for (const auto& task : tasks) {
    Stack env(task, config);
    int ok = 0;
    long steps = 0;
    double ret = 0;
    std::array<int, apes::stack::kFailureKinds> causes{};
    std::array<int, apes::stack::kFailureKinds> all_events{};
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
      ++causes[static_cast<std::size_t>(env.failure())];
      for (const auto& ev : env.failure_events()) ++all_events[static_cast<std::size_t>(ev.kind)];
      if (events && !env.success()) {
        std::printf("  episode %d (seed %d): %s, progress %zu, t %zu, final segment %d\n", e,
                    1000 + e, std::string(env.failure_cause()).c_str(), env.progress(), env.time(),
                    static_cast<int>(env.expert_segment()));
        for (const auto& ev : env.failure_events())
          std::printf("    step %zu seg %d %s block %d at (%.3f, %.3f, %.3f)\n", ev.step,
                      ev.segment, std::string(apes::stack::failure_name(ev.kind)).c_str(),
                      ev.block, ev.at[0], ev.at[1], ev.at[2]);
      }
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf(
        "{\"task\": \"%s\", \"episodes\": %d, \"noise\": %.3f, \"gain\": %.0f, \"success\": %.3f, "
        "\"mean_return\": %.3f, \"steps\": %ld, \"steps_per_s\": %.0f",
        Stack::task_name(task).c_str(), episodes, config.expert_noise, config.expert_gain,
        static_cast<double>(ok) / episodes, ret / episodes, steps, steps / s);
    std::printf(", \"failed_by_cause\": {");
    for (std::size_t k = 1; k < causes.size(); ++k)
      std::printf("%s\"%s\": %d", k > 1 ? ", " : "",
                  std::string(apes::stack::kFailureNames[k]).c_str(), causes[k]);
    std::printf("}, \"events\": {");
    for (std::size_t k = 1; k + 1 < all_events.size(); ++k)
      std::printf("%s\"%s\": %d", k > 1 ? ", " : "",
                  std::string(apes::stack::kFailureNames[k]).c_str(), all_events[k]);
    std::printf("}}\n");
    std::fflush(stdout);
  }
}
