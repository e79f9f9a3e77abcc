// The two stages as functions, shared by `apes bc`, `apes transfer` and `apes run` (which runs
// both). Their bodies are templates over the environment (bc_impl.hpp, transfer_impl.hpp).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace apes::cli {

struct BcOptions {
  std::string env = "corridor";
  std::string preset = "quick";
  std::uint64_t seed = 0;
  bool seed_given = false;
  std::string out;
  std::string config;
  std::vector<std::string> overrides;
  bool resume = false;          // continue the interrupted run in o.out (resume.hpp)
  std::int64_t inject_nan = 0;  // testing: poison a prior after the checkpoint at this update
};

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
  bool pretrained_high_level = false;  // Table 5: pi^H starts from stage 1's
  bool quiet_table = false;            // `apes run` prints one table for all methods
  bool resume = false;                 // continue the interrupted run in o.out (resume.hpp)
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
