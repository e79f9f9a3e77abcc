// What the Stack domain's subcommands share (expert_stack.cpp, render.cpp): the only headers of
// the `apes` command that include Bullet. Source tasks are accepted by name (source-0-1, ...).
#pragma once

#include <string>

#include "apes/stack.hpp"
#include "environments.hpp"

namespace apes::cli {

template <>
inline constexpr bool kNamedSourceTasks<stack::Stack> = true;

/// Checks that environments.hpp's list (used in --help, which must not include Bullet) names the
/// Stack domain's source tasks.
inline void check_stack_task_names() {
  const auto tasks = stack::Stack::source_tasks();
  bool same = tasks.size() == kStackSourceTaskNames.size();
  for (std::size_t i = 0; same && i < tasks.size(); ++i)
    same = stack::Stack::task_name(tasks[i]) == kStackSourceTaskNames[i];
  check(same, "kStackSourceTaskNames (apps/apes/environments.hpp) differs from Stack's tasks");
}

}  // namespace apes::cli
