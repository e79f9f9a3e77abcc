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
#include "environments.hpp"

namespace apes::cli {

template <>
inline constexpr bool kNamedSourceTasks<stack::Stack> = true;

/// The Stack domain's settings: the expert's noise, gain and release tolerance (which make the
/// demonstrations) and the physics that decides whether its grasps hold. Each can be set with
/// --env-set KEY=VALUE; a run records them all (the block masses are fixed).
template <>
struct EnvironmentSettings<stack::Stack> {
  struct Key {
    std::string_view name;
    double stack::StackConfig::*real = nullptr;
    int stack::StackConfig::*whole = nullptr;
    double low;         // the smallest value allowed
    bool low_included;  // whether `low` itself is allowed
  };
  static constexpr Key kKeys[] = {
      {"expert_noise", &stack::StackConfig::expert_noise, nullptr, 0, true},
      {"expert_gain", &stack::StackConfig::expert_gain, nullptr, 0, true},
      {"over_pad_tolerance", &stack::StackConfig::over_pad_tolerance, nullptr, 0, false},
      {"friction", &stack::StackConfig::friction, nullptr, 0, true},
      {"finger_force", &stack::StackConfig::finger_force, nullptr, 0, false},
      {"finger_speed", &stack::StackConfig::finger_speed, nullptr, 0, false},
      {"substeps", nullptr, &stack::StackConfig::substeps, 1, true},
      {"substep_dt", &stack::StackConfig::substep_dt, nullptr, 0, false},
      {"solver_iterations", nullptr, &stack::StackConfig::solver_iterations, 1, true}};

  static stack::StackConfig config(const std::vector<std::string>& sets) {
    stack::StackConfig c{};
    for (const std::string& item : sets) {
      const auto [key, text] = split_env_set(item);
      const Key* k = nullptr;
      for (const Key& candidate : kKeys)
        if (candidate.name == key) k = &candidate;
      if (k == nullptr) {
        std::vector<std::string_view> names;
        for (const Key& candidate : kKeys) names.push_back(candidate.name);
        throw UsageError("--env-set " + item + ": stack has no setting '" + key +
                         "'; valid settings: " + join(names));
      }
      char* end = nullptr;
      errno = 0;
      const double v = std::strtod(text.c_str(), &end);
      const bool whole_ok = k->whole == nullptr || (v == std::floor(v) && std::fabs(v) < 1e9);
      if (end != text.c_str() + text.size() || errno != 0 || !std::isfinite(v) || !whole_ok)
        throw UsageError("--env-set " + item + ": '" + text + "' is not " +
                         (k->whole ? "a whole number" : "a finite number"));
      if (v < k->low || (v == k->low && !k->low_included))
        throw UsageError("--env-set " + item + ": " + key + " must be " +
                         (k->low_included ? "at least " : "above ") + std::to_string(k->low));
      if (k->real) c.*(k->real) = v;
      if (k->whole) c.*(k->whole) = static_cast<int>(v);
    }
    return c;
  }
  static stack::Stack make(const std::vector<std::string>& sets, std::string_view) {
    return stack::Stack(stack::Stack::source_tasks()[0], config(sets));
  }
  static nlohmann::json json(const stack::Stack& env) {
    const stack::StackConfig& c = env.config();
    nlohmann::json j = nlohmann::json::object();  // sorted by key: kKeys' order does not matter
    for (const Key& k : kKeys) {
      if (k.real) j[std::string(k.name)] = c.*(k.real);
      if (k.whole) j[std::string(k.name)] = c.*(k.whole);
    }
    j["block_masses"] = stack::kBlockMass;
    return j;
  }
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
  const auto& keys = EnvironmentSettings<stack::Stack>::kKeys;
  same = std::size(keys) == kStackSettingNames.size();
  for (std::size_t i = 0; same && i < kStackSettingNames.size(); ++i)
    same = keys[i].name == kStackSettingNames[i];
  check(same, "kStackSettingNames (apps/apes/environments.hpp) differ from Stack's --env-set keys");
}

}  // namespace apes::cli
