// What the Stack domain's translation units share (expert_stack.cpp, render.cpp, bc_stack.cpp,
// transfer_stack.cpp): the only ones of the `apes` command that include Bullet. Source tasks are
// accepted by name (source-0-1, ...).
#pragma once

#include <algorithm>
#include <string>

#include "apes/stack.hpp"
#include "environments.hpp"

namespace apes::cli {

template <>
inline constexpr bool kNamedSourceTasks<stack::Stack> = true;

/// The Stack domain's settings a stage-1 result records: the expert's noise and release tolerance
/// (which make the demonstrations) and the physics that decides whether its grasps hold.
template <>
inline nlohmann::json env_settings<stack::Stack>() {
  const stack::StackConfig c{};
  return {{"expert_noise", c.expert_noise},
          {"expert_gain", c.expert_gain},
          {"over_pad_tolerance", c.over_pad_tolerance},
          {"friction", c.friction},
          {"finger_force", c.finger_force},
          {"finger_speed", c.finger_speed},
          {"substeps", c.substeps},
          {"substep_dt", c.substep_dt},
          {"solver_iterations", c.solver_iterations},
          {"block_masses", stack::kBlockMass}};
}

/// Checks that environments.hpp's lists (used in --help and by `apes sweep`, which must not
/// include Bullet) name the Stack domain's source and transfer tasks.
inline void check_stack_task_names() {
  const auto tasks = stack::Stack::source_tasks();
  bool same = tasks.size() == kStackSourceTaskNames.size();
  for (std::size_t i = 0; same && i < tasks.size(); ++i)
    same = stack::Stack::task_name(tasks[i]) == kStackSourceTaskNames[i];
  const auto transfer = stack::Stack::transfer_task_names();
  same = same && std::equal(transfer.begin(), transfer.end(), kStackTransferTaskNames.begin(),
                            kStackTransferTaskNames.end());
  check(same, "kStack*TaskNames (apps/apes/environments.hpp) differ from Stack's tasks");
}

}  // namespace apes::cli
