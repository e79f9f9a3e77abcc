// CorridorMaze's run-time settings (CorridorMazeConfig) as a run records them and a user sets
// them: `w`, the move bins' width (appendix C.1's 0.9), and `otherwise`, what an action in
// neither of the agent's corridor bins does ("hallway", the paper's literal "0, otherwise" and
// the default, or "stay", our former reading).
//
// A run records its settings (the `apes` command: stage 1's DIR/env.json, stage 2's run.json
// "env_settings") unless they are w 0.9 with "stay", the settings of every run made before they
// were recorded: so a run that records none was made with those, and reading its settings back
// gives them (corridor_config_from_json).
#pragma once

#include <array>
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "apes/core/error.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/io/json_file.hpp"

namespace apes::io {

/// The settings' names, as `--env-set` and Python's keyword arguments take them.
inline constexpr std::array<std::string_view, 2> kCorridorSettingNames{"w", "otherwise"};

/// The settings of every CorridorMaze run made before they were recorded.
inline constexpr CorridorMazeConfig kUnrecordedCorridor{0.9, CorridorOtherwise::stay};

inline constexpr std::string_view corridor_otherwise_name(CorridorOtherwise o) {
  return o == CorridorOtherwise::hallway ? "hallway" : "stay";
}

/// Sets one setting from its text ("w" = "0.5", "otherwise" = "hallway"); the problem, naming the
/// setting and its valid values, when the key or the value is not one.
inline std::optional<std::string> set_corridor_setting(CorridorMazeConfig& c, std::string_view key,
                                                       const std::string& text) {
  if (key == "w") {
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || errno != 0 || !(v > 0 && v <= 1))
      return "w is the bins' width, a number in (0, 1], not '" + text + "'";
    c.w = v;
    return std::nullopt;
  }
  if (key == "otherwise") {
    if (text == "hallway") {
      c.otherwise = CorridorOtherwise::hallway;
    } else if (text == "stay") {
      c.otherwise = CorridorOtherwise::stay;
    } else {
      return "otherwise is 'hallway' (back to the hallway, the paper's literal \"0, otherwise\", "
             "the default) or 'stay' (no move), not '" +
             text + "'";
    }
    return std::nullopt;
  }
  std::string names;
  for (std::string_view n : kCorridorSettingNames)
    names += (names.empty() ? "" : ", ") + std::string(n);
  return "corridor has no setting '" + std::string(key) + "'; valid settings: " + names;
}

/// The settings as a run records them: null for kUnrecordedCorridor (see above), else every one.
inline nlohmann::json corridor_settings_json(const CorridorMazeConfig& c) {
  if (c == kUnrecordedCorridor) return nullptr;
  return {{"w", c.w}, {"otherwise", std::string(corridor_otherwise_name(c.otherwise))}};
}

/// The settings in `settings` (a run's record of them, read from `where`): kUnrecordedCorridor
/// when it is null (see above). Throws apes::Error naming a bad entry.
inline CorridorMazeConfig corridor_config_from_settings(const nlohmann::json& settings,
                                                        const std::string& where) {
  CorridorMazeConfig c = kUnrecordedCorridor;
  if (settings.is_null()) return c;
  if (!settings.is_object()) throw Error("must be an object of settings", where);
  for (const auto& [key, value] : settings.items()) {
    std::string text;
    if (key == "w" && value.is_number())
      text = nlohmann::json(value.get<double>()).dump();
    else if (value.is_string())
      text = value.get<std::string>();
    else
      throw Error(key + " has the value " + value.dump() + " of the wrong type", where);
    if (auto problem = set_corridor_setting(c, key, text)) throw Error(*problem, where);
  }
  return c;
}

/// The settings a stage-2 run was made with, from its run.json (`run`, in `run_dir`): its
/// "env_settings", or kUnrecordedCorridor when it records none.
inline CorridorMazeConfig corridor_config_from_json(const nlohmann::json& run,
                                                    const std::filesystem::path& run_dir) {
  if (!run.is_object() || !run.contains("env_settings")) return kUnrecordedCorridor;
  return corridor_config_from_settings(run.at("env_settings"),
                                       (run_dir / "run.json").string() + ": env_settings");
}

/// The settings a stage-1 run (the `apes bc` folder `dir`) was made with: its env.json, or
/// kUnrecordedCorridor when it has none.
inline CorridorMazeConfig corridor_config_of_stage1(const std::filesystem::path& dir) {
  const std::filesystem::path file = dir / "env.json";
  if (!std::filesystem::exists(file)) return kUnrecordedCorridor;
  return corridor_config_from_settings(read_json(file), file.string());
}

}  // namespace apes::io
