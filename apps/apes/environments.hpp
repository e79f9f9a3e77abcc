// The environments the `apes` command knows by name, and their task names. Every subcommand
// that takes --env / --task goes through here, so names and messages are the same everywhere.
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "apes/env.hpp"
#include "command.hpp"

namespace apes::cli {

inline constexpr std::array<std::string_view, 2> kEnvironmentNames{"corridor", "pendulum"};

/// Pseudo-task of task environments: a uniformly drawn source task each episode (stage 1).
inline constexpr std::string_view kSourceTask = "source";
/// The only task of a task-free environment.
inline constexpr std::string_view kNoTask = "none";

template <class Range>
std::string join(const Range& names) {
  std::string s;
  for (const auto& n : names) {
    if (!s.empty()) s += ", ";
    s += std::string_view(n);
  }
  return s;
}

/// Calls f(env) with a fresh environment of the named kind; a usage error lists the names.
template <class F>
decltype(auto) with_environment(std::string_view name, F&& f) {
  if (name == "corridor") {
    apes::CorridorMaze<> env;
    return f(env);
  }
  if (name == "pendulum") {
    apes::Pendulum env;
    return f(env);
  }
  throw UsageError(std::string("unknown environment '") + std::string(name) +
                   "'; valid environments: " + join(kEnvironmentNames));
}

/// The task names environment E accepts; the first is the default.
template <Environment E>
std::vector<std::string> task_names() {
  if constexpr (TaskEnvironment<E>) {
    std::vector<std::string> names;
    for (std::string_view n : E::transfer_task_names()) names.emplace_back(n);
    names.emplace_back(kSourceTask);
    return names;
  } else {
    return {std::string(kNoTask), "default"};
  }
}

/// Checks a task name for E ("" means the default) and returns its canonical form.
template <Environment E>
std::string resolve_task(std::string_view name, std::string_view env_name) {
  const std::vector<std::string> names = task_names<E>();
  if (name.empty()) return names.front();
  if constexpr (!TaskEnvironment<E>) {
    if (name == "default") return std::string(kNoTask);
  }
  for (const auto& n : names)
    if (n == name) return n;
  throw UsageError(std::string("unknown task '") + std::string(name) + "' for environment '" +
                   std::string(env_name) + "'; valid tasks: " + join(names));
}

/// Prepares env for the next episode of `task` (a resolved name): a named transfer task, or a
/// fresh uniformly drawn source task for "source".
template <Environment E>
void select_task(E& env, std::string_view task, Rng& rng) {
  if constexpr (TaskEnvironment<E>) {
    if (task == kSourceTask) {
      const auto tasks = E::source_tasks();
      env.set_task(tasks[rng.below(std::size(tasks))]);
    } else {
      env.set_task(E::transfer_task(task));
    }
  } else {
    (void)env;
    (void)task;
    (void)rng;
  }
}

}  // namespace apes::cli
