// The types around apes::Stage2 (algo/stage2.hpp): what a stage-2 method declares, the stage-1
// modules a method reuses (Stage1Modules), and what training reports (losses, progress, result).
#pragma once

#include <concepts>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "apes/algo/stage1_config.hpp"
#include "apes/core/types.hpp"
#include "apes/igf.hpp"
#include "apes/policy.hpp"

namespace apes {

/// A stage-2 method: its run-time name, its prior (a PriorSpec, or any other type for "none"),
/// pi's shape (an actor tag of algo/stage2_actors.hpp: actor::Flat, actor::FrozenLow,
/// actor::Hierarchical) and its policy objective (algo/stage2_objectives.hpp:
/// objective::LatentLevel, objective::ActionLevel, objective::Sac); methods/priors.hpp.
template <class M>
concept Stage2Method = requires {
  { M::name } -> std::convertible_to<std::string_view>;
  typename M::prior;
  typename M::actor;
  typename M::objective;
  { M::objective::level } -> std::convertible_to<KlLevel>;
  { M::actor::reuses_low_level } -> std::convertible_to<bool>;
};

/// Where the reused modules come from: a stage-1 checkpoint directory (Stage1::save_checkpoint)
/// and the module sizes of that run (its config.json).
struct Stage1Modules {
  std::filesystem::path checkpoint;
  std::vector<std::int64_t> high_hidden = {512, 512};
  std::vector<std::int64_t> low_hidden = {512, 512};
  std::vector<std::int64_t> prior_hidden = {512, 512};
  double low_log_std_min = -20, low_log_std_max = -3;
  double prior_log_std_min = -20, prior_log_std_max = 2;
  igf::MaskForm mask_form = igf::MaskForm::Rescaled;  // the attentive prior's mask
  bool scale_prior_inputs = false;                    // prior_input_scale "layout"
  bool drop_prior_flags = false;                      // prior_validity_flags "drop"
  bool drop_policy_flags = false;                     // policy_validity_flags "drop"

  /// The modules of a stage-1 run with configuration `c` whose checkpoint is in `dir`.
  static Stage1Modules of(const Stage1Config& c, std::filesystem::path dir) {
    Stage1Modules m;
    m.checkpoint = std::move(dir);
    m.high_hidden = c.high_hidden;
    m.low_hidden = c.low_hidden;
    m.prior_hidden = c.prior_hidden;
    m.low_log_std_min = c.low_log_std_min;
    m.low_log_std_max = c.low_log_std_max;
    m.prior_log_std_min = c.prior_log_std_min;
    m.prior_log_std_max = c.prior_log_std_max;
    m.mask_form = igf::mask_form(c.mask_form);
    m.scale_prior_inputs = c.prior_input_scale == "layout";
    m.drop_prior_flags = c.prior_validity_flags == "drop";
    m.drop_policy_flags = c.policy_validity_flags == "drop";
    return m;
  }
};

/// The losses and statistics of one update.
struct Stage2Losses {
  double critic = 0;       // sum_i masked_mean((Q_i - Y)^2) / 2
  double q_mean = 0;       // mean online min Q at the policy's actions
  double kl_prior = 0;     // E KL(pi || pi_0) at the method's level (0 without a prior)
  double kl_uniform = 0;   // E KL(pi || U) at the method's level (sampled at level a)
  double alpha = 0;        // SAC temperature (RecSac, HierRecSac), else 0
  double ratio_mean = 0;   // mean truncated importance weight c_t / lambda
  double target_mean = 0;  // mean Retrace target
};

struct Stage2Progress {
  std::int64_t env_steps = 0;
  std::int64_t total_env_steps = 0;
  std::int64_t updates = 0;
  std::int64_t episodes = 0;
  double seconds = 0;
  double train_return = 0;   // mean return of the last (up to) 20 training episodes
  double eval_return = NAN;  // the latest learning-curve point (NaN before the first)
  const Stage2Losses* losses = nullptr;
};

struct Stage2Result {
  double return_mean = 0, return_std = 0, success_rate = 0;
  std::int64_t eval_episodes = 0;
  std::int64_t env_steps = 0, updates = 0, episodes = 0;
  double train_seconds = 0;
  std::vector<std::pair<std::int64_t, double>> curve;  // [env_steps, return_mean]
};

}  // namespace apes
