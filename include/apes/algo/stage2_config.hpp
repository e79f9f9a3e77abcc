// apes::Stage2Config: every hyperparameter of stage 2 (KL-regularised off-policy transfer RL with
// Retrace and double Q; appendix A.3 and D.3, table "Reinforcement Learning Setup"), with three
// presets for any transfer task (stage2_preset(name, task, values), a task's own values in
// Stage2TaskValues; the toolkit's tasks, CorridorMaze's sparse-2 and semi-sparse-4 and Stack's
// blocks-4, take theirs from apes::paper::stage2_preset(name, task), paper/presets.hpp):
//   paper  the appendix table exactly: Q lr 3e-6 (sparse-2) / 3e-5 (semi-sparse-4, blocks-4),
//          pi lr 3e-4, beta_0 1e-2 / 1e-1 / 5e-2, beta_u 1e-2 / 0 / 5e-4, Q update rate 6e-4,
//          Retrace lambda 0.99, batch 128 whole episodes, (512, 512) everywhere, 1.5e5 env steps
//          for methods with a prior and 1e6 for the others (Table 2's caption), one update per
//          env step (softlearning's default, which the paper keeps);
//   quick  fits this 2-core machine (docs/stage2.md gives the budget and its wall time);
//   smoke  seconds, for tests.
// The JSON binding (strict keys) is the struct's own fields(), through io/config.hpp: the keys are
// the member names. A new hyperparameter is one member here, with its default, its comment, its
// field() entry and, where it needs one, a line in validate():
//   apes::Stage2Config cfg = apes::stage2_preset("quick", "my-task", {});
//   apes::io::load_config("my.json", cfg);        // overlay: only the file's keys change
//   apes::io::save_config(out / "config.json", cfg);
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include "apes/core/error.hpp"
#include "apes/io/config.hpp"
#include "apes/io/size_limits.hpp"

namespace apes {

struct Stage2Config {
  std::string preset = "paper";  // which preset the values started from (informational)
  std::string task;              // the transfer task the preset was made for (a name; required)
  std::uint64_t seed = 0;        // every random number of the run derives from it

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
                                       // state, every preset's default (docs/deviations.md)
  // The validity flags of the networks stage 2 makes (a new pi^H, pi^L or flat pi, and the
  // critic): "keep" (ours) or "drop" (the paper's zero padding alone: multiplied by 0). Modules
  // reused from stage 1 keep the setting they were trained with (its policy_validity_flags).
  // docs/fidelity.md section 9.
  std::string validity_flags = "keep";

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
    if (validity_flags != "keep" && validity_flags != "drop")
      return "validity_flags must be keep or drop";
    return std::nullopt;
  }

  /// A network whose layers, parameters or activations exceed io/size_limits.hpp's limits.
  std::optional<std::string> size_problem() const {
    if (auto p = io::network_size_problem("high_hidden", high_hidden, batch_episodes)) return p;
    if (auto p = io::network_size_problem("low_hidden", low_hidden, batch_episodes)) return p;
    if (auto p = io::network_size_problem("critic_hidden", critic_hidden, batch_episodes)) return p;
    return std::nullopt;
  }

  /// The JSON binding (io/config.hpp): every member is a key, its name the member's; an unknown
  /// key, a wrong type or a value out of range is an apes::Error naming the key and the file.
  static auto fields() {
    using namespace io;
    // Upper bounds far beyond any setting of the paper, so that a typo (an extra zero or two) is
    // an error instead of an allocation of gigabytes.
    const in_range kWidths(1, 65536), kBatch(1, 65536), kReplay(1, 1000000);
    using C = Stage2Config;
    return std::tuple{
        field("preset", &C::preset, "preset the values started from",
              one_of{"paper", "quick", "smoke", "custom"}),
        field("task", &C::task, "transfer task (the environment's name for it)", non_empty{}),
        field("seed", &C::seed, "seed of every random number of the run"),
        field("env_steps", &C::env_steps, "environment steps in total", positive{}),
        field("warmup_steps", &C::warmup_steps, "env steps collected before the first update",
              non_negative{}),
        field("update_every", &C::update_every, "env steps between update rounds", positive{}),
        field("updates_per_round", &C::updates_per_round, "gradient steps per round", positive{}),
        field("batch_episodes", &C::batch_episodes, "whole episodes per update (paper 128)",
              kBatch),
        field("replay_capacity", &C::replay_capacity, "episodes the replay keeps", kReplay),
        field("high_hidden", &C::high_hidden, "the new pi^H's hidden widths", non_empty{}, kWidths),
        field("low_hidden", &C::low_hidden, "a new pi^L's (or the flat pi's) hidden widths",
              non_empty{}, kWidths),
        field("critic_hidden", &C::critic_hidden, "the critics' hidden widths", non_empty{},
              kWidths),
        field("low_log_std_min", &C::low_log_std_min, "a new pi^L's log-std lower bound"),
        field("low_log_std_max", &C::low_log_std_max, "a new pi^L's log-std upper bound"),
        field("pretrained_high_level", &C::pretrained_high_level,
              "start pi^H from the stage-1 run's pi^H (Table 5, covariate shift)"),
        field("gamma", &C::gamma, "discount", in_range(0.0, 1.0)),
        field("retrace_lambda", &C::retrace_lambda, "Retrace lambda (paper 0.99)",
              in_range(0.0, 1.0)),
        field("q_lr", &C::q_lr, "critic learning rate (0 would train nothing)", positive{},
              in_range(0.0, 1.0)),
        field("pi_lr", &C::pi_lr, "policy learning rate (0 would train nothing)", positive{},
              in_range(0.0, 1.0)),
        field("tau", &C::tau, "Q update rate (Polyak; paper 6e-4; 0: the targets never move)",
              positive{}, in_range(0.0, 1.0)),
        field("beta_0", &C::beta_0, "weight of KL(pi || pi_0)", non_negative{}),
        field("beta_u", &C::beta_u, "weight of KL(pi || uniform)", non_negative{}),
        field("target_entropy_per_dim", &C::target_entropy_per_dim,
              "SAC temperature target per action dimension (softlearning -1)"),
        field("initial_alpha", &C::initial_alpha, "SAC temperature at the start", positive{}),
        field("alpha_lr", &C::alpha_lr,
              "SAC temperature learning rate (0: the temperature stays initial_alpha, with a "
              "warning)",
              in_range(0.0, 1.0)),
        field("grad_clip", &C::grad_clip, "global gradient-norm clip of pi, 0 = off",
              non_negative{}),
        field("q_grad_clip", &C::q_grad_clip, "global gradient-norm clip of the critics, 0 = off",
              non_negative{}),
        field("action_clip", &C::action_clip, "|a| clip of stored actions before atanh",
              in_range(0.5, 0.999999)),
        field("bootstrap_time_limit", &C::bootstrap_time_limit,
              "a time-limit end bootstraps from V(x_L) (false: no bootstrap, as a terminal end)"),
        field("validity_flags", &C::validity_flags,
              "the validity flags of stage 2's new networks (policy and critic): keep (ours) or "
              "drop (the paper's zero padding alone)",
              one_of{"keep", "drop"}),
        field("eval_every", &C::eval_every, "env steps between learning-curve points", positive{}),
        field("curve_episodes", &C::curve_episodes, "episodes per learning-curve point",
              positive{}),
        field("eval_episodes", &C::eval_episodes, "episodes of the final evaluation (paper 100)",
              positive{}),
        field("eval_deterministic", &C::eval_deterministic,
              "evaluate with argmax z and mean actions instead of samples"),
        field("log_every", &C::log_every, "env steps between progress reports and metrics rows",
              positive{}),
        field("checkpoint_every", &C::checkpoint_every,
              "env steps between training-state checkpoints (for --resume), 0 = off",
              non_negative{})};
  }
};

/// A transfer task's own values in the paper's appendix table ("Reinforcement Learning Setup"):
/// its critic's learning rate, its KL weights and how a time-limit end is treated. The defaults
/// are Stage2Config's, the paper's sparse-2 values; apes::paper::stage2_preset gives each of the
/// toolkit's tasks its own.
struct Stage2TaskValues {
  double q_lr = Stage2Config{}.q_lr;  // the paper preset's Q learning rate (quick: 3e-4 for all)
  double beta_0 = Stage2Config{}.beta_0;  // weight of KL(pi || pi_0)
  double beta_u = Stage2Config{}.beta_u;  // weight of KL(pi || uniform)
  bool bootstrap_time_limit = Stage2Config{}.bootstrap_time_limit;
};

/// The named presets ("paper", "quick", "smoke") for the transfer task `task` of any environment,
/// with the task's own values `values` (the paper's sparse-2 values unless given). `with_prior`:
/// the method reuses stage-1 modules (the paper's Table 2 gives those 1.5e5 env steps and the
/// others 1e6; quick and smoke give every method the same budget). The toolkit's own tasks take
/// their values and budgets from apes::paper::stage2_preset (paper/presets.hpp). Throws
/// apes::Error for another preset name or an empty task.
inline Stage2Config stage2_preset(std::string_view name, std::string_view task,
                                  const Stage2TaskValues& values, bool with_prior = true) {
  if (task.empty()) throw Error("the transfer task's name is empty", "stage2 preset");
  Stage2Config c;
  c.task = std::string(task);
  c.q_lr = values.q_lr;
  c.beta_0 = values.beta_0;
  c.beta_u = values.beta_u;
  c.bootstrap_time_limit = values.bootstrap_time_limit;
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

namespace apes::io {
APES_IO_PRECOMPILED_CONFIG(::apes::Stage2Config)
}  // namespace apes::io
