// apes::Stage2Config: every hyperparameter of stage 2 (KL-regularised off-policy transfer RL with
// Retrace and double Q; appendix A.3 and D.3, table "Reinforcement Learning Setup"), with three
// presets per transfer task (CorridorMaze's sparse-2 and semi-sparse-4, Stack's blocks-4; task
// names are unique across environments, so the task names the environment too):
//   paper  the appendix table exactly: Q lr 3e-6 (sparse-2) / 3e-5 (semi-sparse-4, blocks-4),
//          pi lr 3e-4, beta_0 1e-2 / 1e-1 / 5e-2, beta_u 1e-2 / 0 / 5e-4, Q update rate 6e-4,
//          Retrace lambda 0.99, batch 128 whole episodes, (512, 512) everywhere, 1.5e5 env steps
//          for methods with a prior and 1e6 for the others (Table 2's caption), one update per
//          env step (softlearning's default, which the paper keeps);
//   quick  fits this 2-core machine (docs/stage2.md gives the budget and its wall time);
//   smoke  seconds, for tests.
// The JSON binding (strict keys) is io/stage2_config.hpp; the keys are the member names.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "apes/core/error.hpp"

namespace apes {

struct Stage2Config {
  std::string preset = "paper";   // which preset the values started from (informational)
  std::string task = "sparse-2";  // the transfer task the preset was made for
  std::uint64_t seed = 0;         // every random number of the run derives from it

  // --- data -------------------------------------------------------------------------------------
  std::int64_t env_steps = 150000;       // environment steps in total (paper: 1.5e5 with a prior)
  std::int64_t warmup_steps = 1000;      // collected before the first update (softlearning: 1000)
  std::int64_t update_every = 1;         // env steps between update rounds
  std::int64_t updates_per_round = 1;    // gradient steps per round (paper: 1 per env step)
  std::int64_t batch_episodes = 128;     // whole episodes per update (paper: 128)
  std::int64_t replay_capacity = 10000;  // episodes kept (softlearning: 1e6 transitions)

  // --- modules (appendix D, table "Feedforward Module") ---------------------------------------
  std::vector<std::int64_t> high_hidden = {512, 512};    // the new pi^H
  std::vector<std::int64_t> low_hidden = {512, 512};     // a new pi^L (or RecSAC's flat pi)
  std::vector<std::int64_t> critic_hidden = {512, 512};  // Q_1, Q_2 and their targets
  double low_log_std_min = -20;  // a new pi^L's log-std bounds (softlearning's [-20, 2])
  double low_log_std_max = 2;
  bool pretrained_high_level = false;  // Table 5: start pi^H from stage 1's pi^H (and train it)

  // --- RL (table "Reinforcement Learning Setup") ----------------------------------------------
  double gamma = 0.99;                 // discount (softlearning's default)
  double retrace_lambda = 0.99;        // Retrace lambda
  double q_lr = 3e-6;                  // Q learning rate (sparse-2 3e-6, semi-sparse-4 3e-5)
  double pi_lr = 3e-4;                 // pi learning rate
  double tau = 6e-4;                   // the Q update rate (Polyak)
  double beta_0 = 1e-2;                // weight of KL(pi || pi_0) at the method's level
  double beta_u = 1e-2;                // weight of KL(pi || uniform) at the method's level
  double target_entropy_per_dim = -1;  // SAC temperature target / |A| (softlearning: -|A|)
  double initial_alpha = 1;            // SAC temperature at the start (softlearning: 1)
  double alpha_lr = 3e-4;              // SAC temperature learning rate
  double grad_clip = 0;                // global gradient-norm clip of pi, 0 = off (paper: none)
  double q_grad_clip = 0;              // global gradient-norm clip of both critics, 0 = off
  double action_clip = 0.999;          // |a| clip of stored actions before atanh
  bool bootstrap_time_limit = false;   // true: a time-limit end bootstraps from V(x_L) (issue 5,
                                       // DESIGN.md); false: it ends the return like a terminal
                                       // state, CorridorMaze's default (docs/deviations.md)

  // --- evaluation and output ------------------------------------------------------------------
  std::int64_t eval_every = 5000;    // env steps between learning-curve evaluations
  std::int64_t curve_episodes = 10;  // episodes per learning-curve point
  std::int64_t eval_episodes = 100;  // episodes of the final evaluation (Table 2: 100)
  bool eval_deterministic = false;   // sampled actions (see docs/stage2.md); true: argmax z, mean
  std::int64_t log_every = 1000;     // env steps between progress reports (and metrics rows)
  std::int64_t checkpoint_every = 10000;  // env steps between training-state checkpoints, 0 = off

  /// Gradient steps the configuration implies.
  std::int64_t total_updates() const {
    if (env_steps <= warmup_steps) return 0;
    return (env_steps - warmup_steps) / update_every * updates_per_round;
  }

  /// Cross-field checks; a problem as text, or nothing.
  std::optional<std::string> validate() const {
    if (task.empty()) return "task must name the transfer task";
    if (warmup_steps < 0 || warmup_steps >= env_steps)
      return "warmup_steps must lie in [0, env_steps)";
    if (!(low_log_std_min < low_log_std_max))
      return "low_log_std_min must be below low_log_std_max";
    return std::nullopt;
  }
};

/// The named presets ("paper", "quick", "smoke") for a transfer task: the paper's values of
/// "sparse-2", "semi-sparse-4" or "blocks-4", and sparse-2's for the task of an environment of
/// your own (any other name). `with_prior`: the method reuses stage-1 modules (the paper's Table
/// 2 gives those 1.5e5 env steps and the others 1e6; quick and smoke give every method the same
/// budget). Throws apes::Error for another preset name or an empty task.
inline Stage2Config stage2_preset(std::string_view name, std::string_view task,
                                  bool with_prior = true) {
  Stage2Config c;
  c.task = std::string(task);
  if (task == "semi-sparse-4") {
    c.q_lr = 3e-5;
    c.beta_0 = 1e-1;
    c.beta_u = 0;
  } else if (task == "blocks-4") {
    c.q_lr = 3e-5;
    c.beta_0 = 5e-2;
    c.beta_u = 5e-4;
    c.bootstrap_time_limit = true;  // Stack's runs were measured with it (docs/deviations.md)
  } else if (task.empty()) {
    throw Error("the transfer task's name is empty", "stage2 preset");
  }
  // sparse-2 and a task of your own environment: the paper's sparse-2 values (the struct's
  // defaults: Q lr 3e-6 in the paper preset, beta_0 = beta_u = 1e-2); set what your task needs.
  if (name == "paper") {
    c.env_steps = with_prior ? 150000 : 1000000;
    return c;
  }
  if (name == "quick") {
    // The paper's env-step budget of a method with a prior (1.5e5), for every method alike,
    // with 4x fewer gradient steps of 8x smaller batches and (128, 128) networks
    // (docs/stage2.md): the critic's learning rate and the Q update rate are softlearning's
    // defaults (3e-4, 5e-3) so that Q and its targets move within the budget.
    c.preset = "quick";
    c.env_steps = 150000;
    c.warmup_steps = 1000;
    c.update_every = 4;
    c.updates_per_round = 1;
    c.batch_episodes = 16;
    c.replay_capacity = 2000;
    c.high_hidden = {128, 128};
    c.low_hidden = {128, 128};
    c.critic_hidden = {128, 128};
    c.q_lr = 3e-4;
    c.tau = 5e-3;
    c.eval_every = 10000;
    c.curve_episodes = 20;
    c.log_every = 500;
    c.checkpoint_every = 2500;
    if (task == "blocks-4") {
      // docs/stack.md: four update rounds per 65-step episode (one every 16 env steps); one run
      // is a few tens of minutes on one core.
      c.env_steps = 40000;
      c.warmup_steps = 1300;
      c.update_every = 16;
      c.replay_capacity = 1000;
      c.eval_every = 5000;
      c.curve_episodes = 10;
      c.log_every = 1000;
      c.checkpoint_every = 5000;
    }
    return c;
  }
  if (name == "smoke") {
    c.preset = "smoke";
    c.env_steps = 600;
    c.warmup_steps = 120;
    c.update_every = 10;
    c.updates_per_round = 1;
    c.batch_episodes = 4;
    c.replay_capacity = 100;
    c.high_hidden = {32};
    c.low_hidden = {32};
    c.critic_hidden = {32};
    c.eval_every = 300;
    c.curve_episodes = 2;
    c.eval_episodes = 5;
    c.log_every = 100;
    c.checkpoint_every = 60;  // often, so that the kill-and-resume test meets several
    return c;
  }
  throw Error(
      "unknown stage 2 preset '" + std::string(name) + "'; valid presets: paper, quick, smoke",
      "stage2 preset");
}

}  // namespace apes
