// The types around apes::Stage1 (algo/stage1.hpp): what a stage-1 method declares and what
// training reports (losses, progress, the result with its per-task and per-prior parts, mask
// values).
#pragma once

#include <concepts>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "apes/core/types.hpp"
#include "apes/igf.hpp"
#include "apes/policy.hpp"

namespace apes {

/// A stage-1 method: a run-time name and the prior it trains (methods/ defines the paper's).
template <class M>
concept Stage1Method = requires {
  { M::name } -> std::convertible_to<std::string_view>;
  typename M::prior;
}
&&PriorSpec<typename M::prior>;

/// The losses of one update (policy terms and each prior's KL, in the methods' order).
struct Stage1Losses {
  double nll = 0;     // E[-log pi(a_expert | x)]
  double kl_z_u = 0;  // E[KL(pi^H || uniform)]
  double kl_a_u = 0;  // E_{pi^H}[KL(pi^L || uniform)] (sampled)
  std::vector<double> prior_kl;
  std::vector<double> mask_entropy_log10;
};

struct Stage1Progress {
  std::int64_t update = 0;
  std::int64_t total_updates = 0;
  std::int64_t episodes = 0;  // collected so far
  double seconds = 0;         // since training started
  const Stage1Losses* losses = nullptr;
};

struct Stage1PriorResult {
  std::string name;
  KlLevel kl_level = KlLevel::z;
  double kl = 0;                  // final distillation KL, nats
  double mask_entropy_log10 = 0;  // H(m) in log10 units (Table 4)
};

/// The deterministic clone and the expert on one source task (eval_episodes_per_task episodes).
struct Stage1TaskResult {
  std::string task;  // E::task_name(task) when the environment has one, else "source-<id>"
  double policy_return_mean = 0;
  double policy_success_rate = 0;
  double expert_return_mean = 0;
  double expert_success_rate = 0;
  /// How the clone's episodes failed, by cause (the environment's failure_cause() at the
  /// episode's end, successes left out); empty for an environment that does not classify them.
  std::map<std::string, std::int64_t> policy_failures;
};

struct Stage1Result {
  std::vector<Stage1PriorResult> priors;
  std::vector<Stage1TaskResult> source_tasks;  // per source task, in E::source_tasks() order
  double policy_return_mean = 0;               // deterministic pi on the source tasks
  double policy_success_rate = 0;
  double expert_return_mean = 0;
  double expert_success_rate = 0;
  double random_return_mean = 0;  // uniform random actions, for comparison
  double final_nll = 0;           // policy NLL over the KL evaluation episodes
  std::int64_t updates = 0;
  std::int64_t episodes = 0;
  double train_seconds = 0;
};

/// One dimension of a learnt mask: what it holds, its weight exp(l - max l) (the factor applied)
/// and its probability softmax(l).
struct MaskValue {
  InputDim dim;
  double weight = 0;
  double probability = 0;
};

}  // namespace apes
