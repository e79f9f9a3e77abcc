// The strict JSON binding of apes::Stage2Config (algo/stage2_config.hpp) through io/config.hpp:
// every member is a key (the member's name); an unknown key, a wrong type or a value out of range
// is an apes::Error naming the key and the file.
//
//   apes::io::Stage2ConfigFile cfg{apes::stage2_preset("quick", "sparse-2")};
//   apes::io::load_config("my.json", cfg);        // overlay: only the file's keys change
//   apes::io::save_config(out / "config.json", cfg);
#pragma once

#include <optional>
#include <string>
#include <tuple>

#include "apes/algo/stage2_config.hpp"
#include "apes/io/config.hpp"
#include "apes/io/size_limits.hpp"

namespace apes::io {

struct Stage2ConfigFile : Stage2Config {
  Stage2ConfigFile() = default;
  explicit Stage2ConfigFile(const Stage2Config& c) : Stage2Config(c) {}

  /// A network whose layers, parameters or activations exceed io/size_limits.hpp's limits.
  std::optional<std::string> size_problem() const {
    if (auto p = network_size_problem("high_hidden", high_hidden, batch_episodes)) return p;
    if (auto p = network_size_problem("low_hidden", low_hidden, batch_episodes)) return p;
    if (auto p = network_size_problem("critic_hidden", critic_hidden, batch_episodes)) return p;
    return std::nullopt;
  }

  static auto fields() {
    // Upper bounds far beyond any setting of the paper, so that a typo (an extra zero or two) is
    // an error instead of an allocation of gigabytes.
    const in_range kWidths(1, 65536), kBatch(1, 65536), kReplay(1, 1000000);
    using C = Stage2ConfigFile;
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

APES_IO_PRECOMPILED_CONFIG(Stage2ConfigFile)

}  // namespace apes::io
