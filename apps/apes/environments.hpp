// The environments the `apes` command knows by name, and their task names. Every subcommand
// that takes --env / --task goes through here, so names and messages are the same everywhere.
//
// The Bullet Stack domain ("stack") is named here but never constructed here: this header stays
// free of Bullet (transfer.cpp and run.cpp include it), and only the translation units that
// serve it (expert_stack.cpp, render.cpp, bc_stack.cpp, transfer_stack.cpp) include
// apes/stack.hpp and stack_cli.hpp.
#pragma once

#include <array>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "apes/env.hpp"
#include "apes/io/corridor_settings.hpp"
#include "command.hpp"

namespace apes::cli {

inline constexpr std::string_view kStackName = "stack";
/// The Stack domain's source tasks by name (Stack::task_name; checked in stack_cli.hpp).
inline constexpr std::array<std::string_view, 6> kStackSourceTaskNames{
    "source-0-1", "source-0-2", "source-0-3", "source-1-2", "source-1-3", "source-2-3"};

/// The Stack domain's transfer tasks by name (Stack::transfer_task_names; checked likewise).
inline constexpr std::array<std::string_view, 1> kStackTransferTaskNames{"blocks-4"};
/// The Stack domain's --env-set keys (stack::kSettings, apes/stack/settings.hpp; stack_cli.hpp's
/// check_stack_task_names checks that the two agree), for `apes sweep`'s check of a spec's env_set.
inline constexpr std::array<std::string_view, 9> kStackSettingNames{
    "expert_noise", "expert_gain", "over_pad_tolerance", "friction",         "finger_force",
    "finger_speed", "substeps",    "substep_dt",         "solver_iterations"};
inline constexpr auto kCorridorTransferTaskNames = CorridorMaze<>::transfer_task_names();
/// CorridorMaze's --env-set keys (apes/io/corridor_settings.hpp, which parses them).
using io::kCorridorSettingNames;

/// One environment the command serves, the command's single entry for it: its --env name, its
/// transfer tasks (the first is --task's default), its --env-set keys, and whether stage 1 and
/// stage 2 run on it (`apes bc`, `transfer`, `run`, `sweep`: a task environment with an expert
/// and presets in apes/paper/presets.hpp). Its stage entry points are run_bc_on / run_transfer_on
/// instantiated for it (bc.cpp and transfer.cpp dispatch by this table's order; an environment
/// that needs a library of its own, as Stack needs Bullet, gets units of its own).
struct CommandEnvironment {
  std::string_view name;
  std::span<const std::string_view> transfer_tasks;
  std::span<const std::string_view> settings;
  bool stages = false;
  bool built = true;  // compiled into this apes (Stack only with APES_CLI_WITH_STACK)
};

#ifdef APES_CLI_WITH_STACK
inline constexpr bool kStackBuilt = true;
#else
inline constexpr bool kStackBuilt = false;
#endif

/// Every environment of the command, in the order of its help texts; the first is the default.
inline constexpr std::array<CommandEnvironment, 3> kEnvironments{{
    {"corridor", kCorridorTransferTaskNames, kCorridorSettingNames, true},
    {"pendulum", {}, {}, false},
    {kStackName, kStackTransferTaskNames, kStackSettingNames, true, kStackBuilt},
}};

/// The names in `names`, comma-separated (for messages).
template <class Range>
std::string join(const Range& names) {
  std::string s;
  for (const auto& n : names) {
    if (!s.empty()) s += ", ";
    s += std::string_view(n);
  }
  return s;
}

/// The names of kEnvironments, for messages.
inline std::vector<std::string_view> environment_names(bool stages_only = false) {
  std::vector<std::string_view> names;
  for (const auto& e : kEnvironments)
    if (e.stages || !stages_only) names.push_back(e.name);
  return names;
}

/// The entry of `name`, or nullptr.
inline const CommandEnvironment* find_environment(std::string_view name) {
  for (const auto& e : kEnvironments)
    if (e.name == name) return &e;
  return nullptr;
}

/// The usage error for an --env on which the stages do not run ("stage 1" or "stage 2").
[[noreturn]] inline void no_stages(std::string_view stage, std::string_view env) {
  std::string valid;
  for (const auto& e : kEnvironments) {
    if (!e.stages) continue;
    valid += std::string(valid.empty() ? "--env " : " or --env ") + std::string(e.name) + " (" +
             join(e.transfer_tasks) + ")";
  }
  throw UsageError(std::string(stage) + " runs on " + valid +
                   ", the environments with source tasks, a scripted expert and presets; got '" +
                   std::string(env) + "'");
}

/// What a subcommand says for --env stack in an apes built without the Stack domain.
[[noreturn]] inline void no_stack_domain() {
  throw UsageError("this apes was built without the Stack domain (cmake -DAPES_WITH_STACK=ON)");
}

/// The transfer task of `apes transfer` and `apes run` when --task is not given: the first of
/// the environment's (corridor: sparse-2, stack: blocks-4); "" for an environment without any.
inline std::string default_transfer_task(std::string_view env) {
  const CommandEnvironment* e = find_environment(env);
  return e != nullptr && !e->transfer_tasks.empty() ? std::string(e->transfer_tasks.front()) : "";
}

/// Pseudo-task of task environments: a uniformly drawn source task each episode (stage 1).
inline constexpr std::string_view kSourceTask = "source";
/// The only task of a task-free environment.
inline constexpr std::string_view kNoTask = "none";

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
  if (name == kStackName)  // its subcommands dispatch it to their own translation units first
    throw UsageError("environment 'stack' is not served by this subcommand");
  throw UsageError(std::string("unknown environment '") + std::string(name) +
                   "'; valid environments: " + join(environment_names()));
}

/// Whether --task also accepts each of E's source tasks by its name (E::task_name, e.g.
/// "source-0-1"). Off by default; the Stack domain turns it on (stack_cli.hpp).
template <class E>
inline constexpr bool kNamedSourceTasks = false;

/// Environment E as a run uses it: its defaults with `apes bc/transfer --env-set KEY=VALUE`
/// over them, and the settings a run records (DIR/env.json, checked by --resume, and result.json's
/// "env_settings"; null: no file, no key). The trainers copy the environment they are given for
/// every episode, so these settings reach training. An environment without settings (the primary
/// template) refuses any --env-set; the Stack domain's are in stack_cli.hpp.
template <class E>
struct EnvironmentSettings {
  static E make(const std::vector<std::string>& sets, std::string_view env_name) {
    if (!sets.empty())
      throw UsageError("--env-set " + sets.front() + ": environment '" + std::string(env_name) +
                       "' has no settings to set (only corridor and stack have)");
    return E();
  }
  static nlohmann::json json(const E&) { return nullptr; }
  /// Whether a run on the defaults records its settings too (DIR/env.json, run.json's
  /// "env_settings"). false: only a run given --env-set records them, so runs on the defaults
  /// keep the files they had before --env-set existed (Stack). true: json() is null exactly for
  /// the settings every run had before they were recorded, so a run that records none was made
  /// with those (CorridorMaze), and --resume can tell it from a run of other settings.
  static constexpr bool kAlwaysRecorded = false;
  /// What a run that records no settings was made with, for messages ("" when unknown).
  static constexpr std::string_view kUnrecorded = "";
};

/// Splits an --env-set item "KEY=VALUE" (a usage error otherwise).
inline std::pair<std::string, std::string> split_env_set(const std::string& item) {
  const std::size_t eq = item.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == item.size())
    throw UsageError("--env-set " + item + ": give KEY=VALUE");
  return {item.substr(0, eq), item.substr(eq + 1)};
}

/// CorridorMaze's settings (apes/io/corridor_settings.hpp): `w` and `otherwise`. A run records
/// them unless they are w 0.9 with `stay`, so a run that records none was made with those.
template <>
struct EnvironmentSettings<CorridorMaze<>> {
  static CorridorMazeConfig config(const std::vector<std::string>& sets) {
    CorridorMazeConfig c{};
    for (const std::string& item : sets) {
      const auto [key, text] = split_env_set(item);
      if (auto problem = io::set_corridor_setting(c, key, text))
        throw UsageError("--env-set " + item + ": " + *problem);
    }
    return c;
  }
  static CorridorMaze<> make(const std::vector<std::string>& sets, std::string_view) {
    return CorridorMaze<>(CorridorMaze<>::source_tasks()[0], config(sets));
  }
  static constexpr bool kAlwaysRecorded = true;
  static constexpr std::string_view kUnrecorded = "--env-set otherwise=stay (w 0.9)";
  static nlohmann::json json(const CorridorMaze<>& env) {
    return io::corridor_settings_json(env.config());
  }
};

/// The task names environment E accepts; the first is the default.
template <Environment E>
std::vector<std::string> task_names() {
  if constexpr (TaskEnvironment<E>) {
    std::vector<std::string> names;
    for (std::string_view n : E::transfer_task_names()) names.emplace_back(n);
    names.emplace_back(kSourceTask);
    if constexpr (kNamedSourceTasks<E>)
      for (const auto& t : E::source_tasks()) names.push_back(E::task_name(t));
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
      return;
    }
    if constexpr (kNamedSourceTasks<E>) {
      for (const auto& t : E::source_tasks())
        if (E::task_name(t) == task) {
          env.set_task(t);
          return;
        }
    }
    env.set_task(E::transfer_task(task));
  } else {
    (void)env;
    (void)task;
    (void)rng;
  }
}

}  // namespace apes::cli
