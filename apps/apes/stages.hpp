// The two stages as functions, shared by `apes bc`, `apes transfer` and `apes run` (which runs
// both). Their bodies are templates over the environment (bc_impl.hpp, transfer_impl.hpp).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "apes/core/error.hpp"
#include "apes/io/json_file.hpp"

namespace apes::cli {

struct BcOptions {
  std::string env = "corridor";
  std::string preset = "quick";
  std::uint64_t seed = 0;
  bool seed_given = false;
  std::string out;
  std::string config;
  std::vector<std::string> overrides;
  std::vector<std::string> env_sets;  // --env-set KEY=VALUE: the environment's settings
  bool resume = false;          // continue the interrupted run in o.out (resume.hpp)
  bool overwrite = false;       // replace the stage-1 run in o.out (output.hpp)
  std::int64_t inject_nan = 0;  // testing: poison a prior after the checkpoint at this update
};

/// A config key that the command line owns, and its option.
struct OwnedKey {
  std::string_view key, option;
};
inline constexpr OwnedKey kStage1OwnedKeys[] = {{"preset", "--preset"}, {"seed", "--seed"}};
inline constexpr OwnedKey kStage2OwnedKeys[] = {
    {"preset", "--preset"},
    {"seed", "--seed"},
    {"task", "--task"},
    {"pretrained_high_level", "--pretrained-high-level"}};

/// Refuses an override (--set key=value, a sweep's stage1_set and stage2_set) of a key that an
/// option owns: `--set preset=paper` would relabel a run without applying the preset.
template <class Keys>
void refuse_owned_keys(const std::vector<std::string>& overrides, const Keys& owned,
                       const std::string& where) {
  for (const auto& o : overrides) {
    const std::string_view key = std::string_view(o).substr(0, o.find('='));
    for (const OwnedKey& k : owned)
      if (key == k.key)
        throw InputError("the key \"" + std::string(key) + "\" is the command line's: give " +
                             std::string(k.option) + " instead",
                         where + ": " + o);
  }
}

/// A config file (--config) may not relabel the run's preset either: a file that sets only some
/// keys must leave "preset" alone or give --preset's (or "custom", for values of the user's own).
/// A complete config (a run's config.json, every key of `config`) keeps its own label: all its
/// values are its own.
inline void check_config_preset(const std::string& file, const nlohmann::json& config,
                                const std::string& option) {
  const nlohmann::json text = io::read_json(file);
  for (const auto& item : config.items())
    if (!text.contains(item.key())) {
      const std::string preset = config.value("preset", "");
      if (preset != option && preset != "custom")
        throw InputError("the config's preset '" + preset + "' is not --preset '" + option +
                             "' (the preset is chosen with --preset; a file of values of your own "
                             "may say \"custom\")",
                         file);
      return;
    }
}

/// Stage 1 into o.out (config.json, checkpoint/, result.json, attention.json); prints a table.
int run_bc(const BcOptions& o);
/// run_bc on the Stack domain (bc_stack.cpp; in an apes without it, a usage error).
int run_bc_stack(const BcOptions& o);

struct TransferOptions {
  std::string env = "corridor";
  std::string task;  // empty: the env's default (default_transfer_task: sparse-2, blocks-4)
  std::string method = "apes";
  std::string from;  // the stage-1 run directory (needed by methods that reuse modules)
  std::string preset = "quick";
  std::uint64_t seed = 0;
  bool seed_given = false;
  std::string out;
  std::string config;
  std::vector<std::string> overrides;
  std::vector<std::string> env_sets;   // --env-set KEY=VALUE: the environment's settings
  bool pretrained_high_level = false;  // Table 5: pi^H starts from stage 1's
  bool quiet_table = false;            // `apes run` prints one table for all methods
  bool resume = false;                 // continue the interrupted run in o.out (resume.hpp)
  bool overwrite = false;              // replace the stage-2 run in o.out (output.hpp)
  std::int64_t inject_nan = 0;  // testing: poison a critic after the checkpoint at this env step
};

/// Stage 2 into o.out (config.json, metrics.csv, checkpoint/, result.json); returns result.json.
nlohmann::json run_transfer(const TransferOptions& o);
/// run_transfer on the Stack domain (transfer_stack.cpp; in an apes without it, a usage error).
nlohmann::json run_transfer_stack(const TransferOptions& o);

/// The paper's number for a method on a transfer task (Tables 2 and 3: CorridorMaze's sparse-2
/// and semi-sparse-4, Stack's blocks-4): mean and standard deviation over 7 seeds; false when the
/// paper has none.
bool paper_result(const std::string& method, const std::string& task, double& mean, double& std);

}  // namespace apes::cli
