// The Stack domain's settings by name: the expert's noise, gain and release tolerance (which make
// the demonstrations) and the physics that decides whether its grasps hold. The command's
// `--env-set KEY=VALUE` and Python's `apes.Stack(**settings)` set StackConfig through this one
// table; a run records them all (the block masses are fixed).
#pragma once

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "apes/core/error.hpp"
#include "apes/stack/scene.hpp"

namespace apes::stack {

/// One setting: a real or a whole-number member of StackConfig and its lower bound.
struct Setting {
  std::string_view name;
  double StackConfig::*real = nullptr;
  int StackConfig::*whole = nullptr;
  double low;         ///< the smallest value allowed
  bool low_included;  ///< whether `low` itself is allowed
};

inline constexpr Setting kSettings[] = {
    {"expert_noise", &StackConfig::expert_noise, nullptr, 0, true},
    {"expert_gain", &StackConfig::expert_gain, nullptr, 0, true},
    {"over_pad_tolerance", &StackConfig::over_pad_tolerance, nullptr, 0, false},
    {"friction", &StackConfig::friction, nullptr, 0, true},
    {"finger_force", &StackConfig::finger_force, nullptr, 0, false},
    {"finger_speed", &StackConfig::finger_speed, nullptr, 0, false},
    {"substeps", nullptr, &StackConfig::substeps, 1, true},
    {"substep_dt", &StackConfig::substep_dt, nullptr, 0, false},
    {"solver_iterations", nullptr, &StackConfig::solver_iterations, 1, true}};

/// The setting called `name`, or null.
inline const Setting* find_setting(std::string_view name) {
  for (const Setting& s : kSettings)
    if (s.name == name) return &s;
  return nullptr;
}

/// The valid names, comma-separated (for messages).
inline std::string setting_names() {
  std::string out;
  for (const Setting& s : kSettings) out += (out.empty() ? "" : ", ") + std::string(s.name);
  return out;
}

/// Sets `s` to `v` in `c`, or says why `v` is not allowed (and leaves `c` as it was).
inline std::optional<std::string> set(StackConfig& c, const Setting& s, double v) {
  const std::string name(s.name);
  if (!std::isfinite(v)) return name + " must be a finite number";
  if (s.whole != nullptr && !(v == std::floor(v) && std::fabs(v) < 1e9))
    return name + " must be a whole number";
  if (v < s.low || (v == s.low && !s.low_included)) {
    char low[32];
    std::snprintf(low, sizeof low, "%g", s.low);
    return name + " must be " + (s.low_included ? "at least " : "above ") + low;
  }
  if (s.real) c.*(s.real) = v;
  if (s.whole) c.*(s.whole) = static_cast<int>(v);
  return std::nullopt;
}

/// The settings a run recorded: its run.json's "env_settings" (settings_json's object), read
/// back as `set` checks them; StackConfig's defaults when the run has none (it ran on them).
/// `run_dir` names the run in the messages.
inline StackConfig config_from_json(const nlohmann::json& run,
                                    const std::filesystem::path& run_dir) {
  StackConfig c{};
  if (!run.is_object() || !run.contains("env_settings")) return c;
  const std::string where = (run_dir / "run.json").string() + ": env_settings";
  const nlohmann::json& e = run.at("env_settings");
  if (!e.is_object()) throw Error("must be an object of settings", where);
  for (const auto& [key, value] : e.items()) {
    if (key == "block_masses") {
      if (value != nlohmann::json(kBlockMass))
        throw Error("block_masses " + value.dump() + " differ from this build's fixed " +
                        nlohmann::json(kBlockMass).dump(),
                    where);
      continue;
    }
    const Setting* s = find_setting(key);
    if (s == nullptr)
      throw Error("no Stack setting '" + key + "'; valid settings: " + setting_names(), where);
    if (!value.is_number()) throw Error(key + " must be a number, not " + value.dump(), where);
    if (auto problem = set(c, *s, value.get<double>())) throw Error(*problem, where);
  }
  return c;
}

/// Every setting of `c` by name (sorted by key), with the fixed block masses.
inline nlohmann::json settings_json(const StackConfig& c) {
  nlohmann::json j = nlohmann::json::object();
  for (const Setting& s : kSettings) {
    if (s.real) j[std::string(s.name)] = c.*(s.real);
    if (s.whole) j[std::string(s.name)] = c.*(s.whole);
  }
  j["block_masses"] = kBlockMass;
  return j;
}

}  // namespace apes::stack
