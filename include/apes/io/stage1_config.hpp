// The strict JSON binding of apes::Stage1Config (algo/stage1_config.hpp) through io/config.hpp:
// every member is a key (the member's name); an unknown key, a wrong type or a value out of range
// is an apes::Error naming the key and the file.
//
//   apes::io::Stage1ConfigFile cfg{apes::stage1_preset("quick")};   // or ("quick", "stack")
//   apes::io::load_config("my.json", cfg);        // overlay: only the file's keys change
//   apes::io::save_config(out / "config.json", cfg);
//
// (The description lives here, not in algo/, because io/ is the last layer.)
#pragma once

#include <optional>
#include <string>
#include <tuple>

#include "apes/algo/stage1_config.hpp"
#include "apes/io/config.hpp"
#include "apes/io/size_limits.hpp"

namespace apes::io {

struct Stage1ConfigFile : Stage1Config {
  Stage1ConfigFile() = default;
  explicit Stage1ConfigFile(const Stage1Config& c) : Stage1Config(c) {}

  /// A network whose layers, parameters or activations exceed io/size_limits.hpp's limits.
  std::optional<std::string> size_problem() const {
    if (auto p = network_size_problem("high_hidden", high_hidden, batch_episodes)) return p;
    if (auto p = network_size_problem("low_hidden", low_hidden, batch_episodes)) return p;
    if (auto p = network_size_problem("prior_hidden", prior_hidden, batch_episodes)) return p;
    return std::nullopt;
  }

  static auto fields() {
    // Upper bounds far beyond any setting of the paper, so that a typo (an extra zero or two) is
    // an error instead of an allocation of gigabytes.
    const in_range kWidths(1, 65536), kBatch(1, 65536), kReplay(1, 1000000);
    using C = Stage1ConfigFile;
    return std::tuple{
        field("preset", &C::preset, "preset the values started from",
              one_of{"paper", "quick", "smoke", "custom"}),
        field("seed", &C::seed, "seed of every random number of the run"),
        field("episodes", &C::episodes, "episodes collected in total (paper 4000)", positive{}),
        field("warmup_episodes", &C::warmup_episodes, "episodes collected before the first update",
              positive{}),
        field("episodes_per_iteration", &C::episodes_per_iteration,
              "episodes collected between updates", positive{}),
        field("updates_per_iteration", &C::updates_per_iteration,
              "gradient steps after each collection", positive{}),
        field("batch_episodes", &C::batch_episodes, "whole episodes per update (paper 128)",
              kBatch),
        field("replay_capacity", &C::replay_capacity, "episodes the replay keeps", kReplay),
        field("dagger_rate", &C::dagger_rate, "probability of acting with pi (paper 0.1)",
              in_range(0.0, 1.0)),
        field("latents", &C::latents, "K, the categorical latent size (compile-time: 10)",
              one_of{10}),
        field("high_depth", &C::high_depth,
              "pi^H history depth (the trainer's; the command's: 24 on corridor, 5 on stack)",
              in_range(1, 1024)),
        field("high_hidden", &C::high_hidden, "pi^H hidden layer widths", non_empty{}, kWidths),
        field("low_hidden", &C::low_hidden, "pi^L hidden layer widths", non_empty{}, kWidths),
        field("prior_hidden", &C::prior_hidden, "hidden widths of every prior module", non_empty{},
              kWidths),
        field("low_log_std_min", &C::low_log_std_min, "pi^L log-std lower bound"),
        field("low_log_std_max", &C::low_log_std_max, "pi^L log-std cap (deviation: -3)"),
        field("prior_log_std_min", &C::prior_log_std_min, "own/flat prior log-std lower bound"),
        field("prior_log_std_max", &C::prior_log_std_max, "own/flat prior log-std upper bound"),
        field("target_action_clip", &C::target_action_clip,
              "|a| clip of expert targets before atanh", in_range(0.5, 0.999999)),
        field("mask_form", &C::mask_form,
              "the attention mask's form: rescaled x*exp(l-max l) (ours), softmax x*softmax(l) "
              "(the paper's m*x), sigmoid x*sigmoid(l)",
              one_of{"rescaled", "softmax", "sigmoid"}),
        field("prior_input_scale", &C::prior_input_scale,
              "every prior's input: none (raw) or layout (each dimension divided by the "
              "environment's stated bound)",
              one_of{"none", "layout"}),
        field("lr", &C::lr,
              "Adam learning rate of pi and the priors (paper 3e-4; 0 would train nothing)",
              positive{}, in_range(0.0, 1.0)),
        field(
            "mask_lr", &C::mask_lr,
            "Adam learning rate of the attention mask (0: the mask stays uniform, with a warning)",
            in_range(0.0, 1.0)),
        field("mask_delay", &C::mask_delay, "updates before the attention mask starts learning",
              non_negative{}),
        field("beta_z_u", &C::beta_z_u, "weight of KL(pi^H || uniform) (paper 1e-3)",
              non_negative{}),
        field("beta_a_u", &C::beta_a_u, "weight of E KL(pi^L || uniform) (paper 1e-2)",
              non_negative{}),
        field("beta_e", &C::beta_e, "weight of the expert NLL (paper 1)", positive{}),
        field("beta_0", &C::beta_0, "weight of the prior distillation KL (paper 1)", positive{}),
        field("alpha_m", &C::alpha_m, "weight of the mask entropy H(m) (paper 0.1)",
              non_negative{}),
        field("grad_clip", &C::grad_clip, "global gradient-norm clip per module, 0 = off",
              non_negative{}),
        field("eval_episodes_per_task", &C::eval_episodes_per_task,
              "evaluation episodes per source task", positive{}),
        field("kl_eval_episodes", &C::kl_eval_episodes, "episodes the final KLs average over",
              positive{}),
        field("log_every", &C::log_every, "updates between progress reports", positive{}),
        field("checkpoint_every", &C::checkpoint_every,
              "updates between training-state checkpoints (for --resume), 0 = off",
              non_negative{})};
  }
};

APES_IO_PRECOMPILED_CONFIG(Stage1ConfigFile)

}  // namespace apes::io
