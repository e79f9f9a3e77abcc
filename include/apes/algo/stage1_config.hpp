// apes::Stage1Config: every hyperparameter of stage 1 (variational behavioural cloning with DAgger,
// all priors at once; appendix A and D, table "Behavioural Cloning Setup"), with three presets per
// environment (stage1_preset(name, env)):
//   paper  the appendix tables exactly (hidden (512, 512), lr 3e-4, K 10, batch 128 episodes,
//          DAgger 0.1, beta^z_u 1e-3, beta^a_u 1e-2, beta_0 1, alpha_m 0.1; CorridorMaze: pi^H
//          depth 24, 4,000 episodes of 24 steps; Stack: pi^H depth 5, 17,500 episodes of 35
//          steps, section 5.1); what the paper leaves open is marked below;
//   quick  fits this machine (CorridorMaze: <= 5 minutes on one core for the whole of stage 1;
//          Stack: docs/stack.md);
//   smoke  seconds, for tests.
// The JSON binding (strict keys) is io/stage1_config.hpp; the keys are the member names.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "apes/core/error.hpp"
#include "apes/core/types.hpp"

namespace apes {

struct Stage1Config {
  std::string preset = "paper";  // which preset the values started from (informational)
  std::uint64_t seed = 0;        // every random number of the run derives from it

  // --- data (appendix A, algorithm "collect"; appendix D) -------------------------------------
  std::int64_t episodes = 4000;        // episodes collected in total (paper: 4,000 on CorridorMaze)
  std::int64_t warmup_episodes = 128;  // collected before the first update (not in paper)
  std::int64_t episodes_per_iteration = 1;  // collected between updates
  std::int64_t updates_per_iteration = 1;   // gradient steps after each collection (see docs)
  std::int64_t batch_episodes = 128;        // whole episodes per update (paper: 128)
  std::int64_t replay_capacity = 4000;      // episodes kept (paper: all of them)
  double dagger_rate = 0.1;                 // probability of acting with pi (paper: 0.1)

  // --- modules (appendix D, table "Feedforward Module") ---------------------------------------
  std::int64_t latents = 10;     // K, compile-time (Categorical<10>): must be 10
  std::int64_t high_depth = 24;  // pi^H history depth: the trainer's igf::Full<D> (24; Stack 5)
  std::vector<std::int64_t> high_hidden = {512, 512};   // pi^H
  std::vector<std::int64_t> low_hidden = {512, 512};    // pi^L
  std::vector<std::int64_t> prior_hidden = {512, 512};  // every prior module
  double low_log_std_min = -20;    // pi^L log-std bounds (softlearning's minimum)
  double low_log_std_max = -3;     // cap (not in the paper; DESIGN.md calibration; deviation)
  double prior_log_std_min = -20;  // own low levels and flat priors: softlearning's [-20, 2]
  double prior_log_std_max = 2;
  double target_action_clip = 0.999;  // |a| clip before atanh of the expert target
  // The attention mask's form (igf/mask.hpp): "rescaled" x * exp(l - max l) (ours, deviation),
  // "softmax" x * softmax(l) (the paper's literal m (.) x) or "sigmoid" x * sigmoid(l).
  std::string mask_form = "rescaled";
  // Every prior's input before its gate: "none" (the raw values) or "layout" (each dimension
  // divided by the largest value the environment states for it, igf::input_scale; not in the
  // paper). The policy always sees the raw values.
  std::string prior_input_scale = "none";

  // --- optimisation (table "Behavioural Cloning Setup") ---------------------------------------
  double lr = 3e-4;             // pi and every prior network (paper 3e-4)
  double mask_lr = 3e-4;        // the attention mask's logits (paper: not separate; quick 5e-2)
  std::int64_t mask_delay = 0;  // updates before the mask starts learning (not in the paper)
  double beta_z_u = 1e-3;       // KL(pi^H || uniform)
  double beta_a_u = 1e-2;       // E_{pi^H} KL(pi^L || uniform)
  double beta_e = 1;            // the expert term (NLL of the expert action)
  double beta_0 = 1;            // prior distillation weight (gradients stop at pi: scale only)
  double alpha_m = 0.1;         // weight of H(m) in the attentive prior's loss (eq. 3)
  double grad_clip = 0;         // global gradient-norm clip per module, 0 = off (paper: none)

  // --- evaluation and output ------------------------------------------------------------------
  std::int64_t eval_episodes_per_task = 1;  // deterministic policy: one episode per task suffices
  std::int64_t kl_eval_episodes = 512;      // replay episodes the final KLs are averaged over
  std::int64_t log_every = 50;              // updates between progress reports
  std::int64_t checkpoint_every = 250;      // updates between training-state checkpoints, 0 = off

  /// Number of gradient steps the configuration implies.
  std::int64_t total_updates() const {
    const std::int64_t after = episodes - warmup_episodes;
    if (after <= 0) return 0;
    const std::int64_t iterations = (after + episodes_per_iteration - 1) / episodes_per_iteration;
    return iterations * updates_per_iteration;
  }

  /// Cross-field checks; a problem as text, or nothing.
  std::optional<std::string> validate() const {
    if (latents != 10) return "latents is compile-time (Categorical<10>) and must be 10";
    // Any depth: the trainer's pi^H (methods::PolicyOfDepth<D>) fixes it at compile time and
    // Stage1 checks that the two agree; validate(env) holds the command's compiled depths.
    if (high_depth < 1) return "high_depth must be at least 1";
    if (warmup_episodes < 1 || warmup_episodes > episodes)
      return "warmup_episodes must lie in [1, episodes]";
    if (mask_form != "rescaled" && mask_form != "softmax" && mask_form != "sigmoid")
      return "mask_form must be rescaled, softmax or sigmoid";
    if (prior_input_scale != "none" && prior_input_scale != "layout")
      return "prior_input_scale must be none or layout";
    if (!(low_log_std_min < low_log_std_max))
      return "low_log_std_min must be below low_log_std_max";
    if (!(prior_log_std_min < prior_log_std_max))
      return "prior_log_std_min must be below prior_log_std_max";
    return std::nullopt;
  }
  /// validate(), and pi^H's depth must be the compile-time depth on `env` (24 on "corridor", 5 on
  /// "stack").
  std::optional<std::string> validate(std::string_view env) const {
    if (auto problem = validate()) return problem;
    const std::int64_t depth = env == "stack" ? 5 : 24;
    if (env == "stack" && prior_input_scale == "layout")
      return "prior_input_scale layout needs the environment's observation bounds, which stack "
             "does not state";
    if (high_depth != depth)
      return "high_depth is compile-time on " + std::string(env) + " (igf::Full<" +
             std::to_string(depth) + ">) and must be " + std::to_string(depth);
    return std::nullopt;
  }
};

/// The named presets ("paper", "quick", "smoke") of an environment ("corridor", the default, or
/// "stack"). Throws apes::Error for another name.
inline Stage1Config stage1_preset(std::string_view name, std::string_view env = "corridor") {
  if (env != "corridor" && env != "stack")
    throw Error("no stage 1 presets for environment '" + std::string(env) +
                    "'; environments with presets: corridor, stack",
                "stage1 preset");
  const bool stack = env == "stack";
  Stage1Config c;  // the paper's values
  if (stack) {
    // Appendix D, table "Behavioural Cloning Setup" (Stack column), section 5.1: pi^H's depth 5,
    // 17,500 episodes of the two-block source tasks (35 steps each).
    c.high_depth = 5;
    c.episodes = 17500;
    c.replay_capacity = 17500;
  }
  if (name == "paper") return c;
  if (name == "quick") {
    // Measured in docs/stage1.md: about 3,900 updates of 32 episodes at hidden 128 fit in
    // 5 minutes on one core; the mask learns at 5e-2 once pi and the priors had 600 updates.
    c.preset = "quick";
    c.episodes = 2000;
    c.warmup_episodes = 32;
    c.updates_per_iteration = 2;
    c.batch_episodes = 32;
    c.replay_capacity = 2000;
    c.high_hidden = {128, 128};
    c.low_hidden = {128, 128};
    c.prior_hidden = {128, 128};
    c.mask_lr = 5e-2;
    c.mask_delay = 600;
    c.kl_eval_episodes = 256;
    c.checkpoint_every = 500;  // about every 40 s
    if (stack) {
      // docs/stack.md: a quarter more episodes (of 35 steps; Bullet costs about 1 ms a step).
      c.episodes = 2500;
      c.replay_capacity = 2500;
    }
    return c;
  }
  if (name == "smoke") {
    c.preset = "smoke";
    c.episodes = 160;
    c.warmup_episodes = 16;
    c.episodes_per_iteration = 1;
    c.updates_per_iteration = 1;
    c.batch_episodes = 8;
    c.replay_capacity = 160;
    c.high_hidden = {32};
    c.low_hidden = {32};
    c.prior_hidden = {32};
    c.lr = 3e-3;
    c.mask_lr = 1e-2;
    c.kl_eval_episodes = 32;
    c.log_every = 20;
    c.checkpoint_every = 20;  // often, so that the kill-and-resume test meets several
    if (stack) {  // a Stack episode costs about 20 corridor episodes: fewer, for seconds
      c.episodes = 40;
      c.warmup_episodes = 8;
      c.batch_episodes = 4;
      c.replay_capacity = 40;
      c.kl_eval_episodes = 8;
      c.log_every = 8;
      c.checkpoint_every = 8;
    }
    return c;
  }
  throw Error(
      "unknown stage 1 preset '" + std::string(name) + "'; valid presets: paper, quick, smoke",
      "stage1 preset");
}

}  // namespace apes
