// What the Stack domain's translation units share (expert_stack.cpp, render.cpp, bc_stack.cpp,
// transfer_stack.cpp): the only ones of the `apes` command that include Bullet. Source tasks are
// accepted by name (source-0-1, ...).
#pragma once

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "apes/stack.hpp"
#include "apes/stack/settings.hpp"
#include "environments.hpp"

namespace apes::cli {

template <>
inline constexpr bool kNamedSourceTasks<stack::Stack> = true;

/// The Stack domain's settings (stack/settings.hpp), each set with --env-set KEY=VALUE.
template <>
struct EnvironmentSettings<stack::Stack> {
  static stack::StackConfig config(const std::vector<std::string>& sets) {
    stack::StackConfig c{};
    for (const std::string& item : sets) {
      const auto [key, text] = split_env_set(item);
      const stack::Setting* k = stack::find_setting(key);
      if (k == nullptr)
        throw UsageError("--env-set " + item + ": stack has no setting '" + key +
                         "'; valid settings: " + stack::setting_names());
      char* end = nullptr;
      errno = 0;
      const double v = std::strtod(text.c_str(), &end);
      if (end != text.c_str() + text.size() || errno != 0)
        throw UsageError("--env-set " + item + ": '" + text + "' is not a number");
      if (auto problem = stack::set(c, *k, v))
        throw UsageError("--env-set " + item + ": " + *problem);
    }
    return c;
  }
  static stack::Stack make(const std::vector<std::string>& sets, std::string_view) {
    return stack::Stack(config(sets));
  }
  static nlohmann::json json(const stack::Stack& env) { return stack::settings_json(env.config()); }
  // A run on the defaults records them in stage 1 (env.json) but not in stage 2's run.json.
  static constexpr bool kAlwaysRecorded = false;
  static constexpr std::string_view kUnrecorded = "";
};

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
  const auto& keys = stack::kSettings;
  same = std::size(keys) == kStackSettingNames.size();
  for (std::size_t i = 0; same && i < kStackSettingNames.size(); ++i)
    same = keys[i].name == kStackSettingNames[i];
  check(same, "kStackSettingNames (apps/apes/environments.hpp) differ from Stack's --env-set keys");
}

}  // namespace apes::cli
