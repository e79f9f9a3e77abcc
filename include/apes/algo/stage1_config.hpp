// apes::Stage1Config: every hyperparameter of stage 1 (variational behavioural cloning with DAgger,
// all priors at once; appendix A and D, table "Behavioural Cloning Setup"), with three presets
// (stage1_preset(name): CorridorMaze's column, for any environment; the toolkit's environments
// take theirs from apes::paper::stage1_preset(name, env), paper/presets.hpp):
//   paper  the appendix tables exactly (hidden (512, 512), lr 3e-4, K 10, batch 128 episodes,
//          DAgger 0.1, beta^z_u 1e-3, beta^a_u 1e-2, beta_0 1, alpha_m 0.1; CorridorMaze: pi^H
//          depth 24, 4,000 episodes of 24 steps; Stack: pi^H depth 5, 17,500 episodes of 35
//          steps, section 5.1); what the paper leaves open is marked below;
//   quick  fits this machine (CorridorMaze: <= 5 minutes on one core for the whole of stage 1;
//          Stack: docs/stack.md);
//   smoke  seconds, for tests.
// The JSON binding (strict keys) is the struct's own fields(), through io/config.hpp: the keys are
// the member names. A new hyperparameter is one member here, with its default, its comment, its
// field() entry and, where it needs one, a line in validate():
//   apes::Stage1Config cfg = apes::stage1_preset("quick");
//   apes::io::load_config("my.json", cfg);        // overlay: only the file's keys change
//   apes::io::save_config(out / "config.json", cfg);
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include "apes/core/error.hpp"
#include "apes/core/types.hpp"
#include "apes/io/config.hpp"
#include "apes/io/size_limits.hpp"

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
  // Every prior's validity flags (env/history.hpp): "keep" (ours: one flag per block says whether
  // its action is real) or "drop" (the paper's input, zero padding alone: a fixed window
  // multiplies the flags by 0, the attention mask leaves them outside its support).
  // docs/fidelity.md section 8.
  std::string prior_validity_flags = "keep";
  // pi^H's and pi^L's validity flags, the same choice for the policy being cloned (stage 2
  // reuses these modules with the setting they were trained with; its own new networks follow
  // Stage2Config::validity_flags). docs/fidelity.md section 9.
  std::string policy_validity_flags = "keep";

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
    // Stage1 checks that the two agree; paper::stage1_problem holds the command's depths.
    if (high_depth < 1) return "high_depth must be at least 1";
    if (warmup_episodes < 1 || warmup_episodes > episodes)
      return "warmup_episodes must lie in [1, episodes]";
    if (mask_form != "rescaled" && mask_form != "softmax" && mask_form != "sigmoid")
      return "mask_form must be rescaled, softmax or sigmoid";
    if (prior_input_scale != "none" && prior_input_scale != "layout")
      return "prior_input_scale must be none or layout";
    if (prior_validity_flags != "keep" && prior_validity_flags != "drop")
      return "prior_validity_flags must be keep or drop";
    if (policy_validity_flags != "keep" && policy_validity_flags != "drop")
      return "policy_validity_flags must be keep or drop";
    if (!(low_log_std_min < low_log_std_max))
      return "low_log_std_min must be below low_log_std_max";
    if (!(prior_log_std_min < prior_log_std_max))
      return "prior_log_std_min must be below prior_log_std_max";
    return std::nullopt;
  }
  /// A network whose layers, parameters or activations exceed io/size_limits.hpp's limits.
  std::optional<std::string> size_problem() const {
    if (auto p = io::network_size_problem("high_hidden", high_hidden, batch_episodes)) return p;
    if (auto p = io::network_size_problem("low_hidden", low_hidden, batch_episodes)) return p;
    if (auto p = io::network_size_problem("prior_hidden", prior_hidden, batch_episodes)) return p;
    return std::nullopt;
  }

  /// The JSON binding (io/config.hpp): every member is a key, its name the member's; an unknown
  /// key, a wrong type or a value out of range is an apes::Error naming the key and the file.
  static auto fields() {
    using namespace io;
    // Upper bounds far beyond any setting of the paper, so that a typo (an extra zero or two) is
    // an error instead of an allocation of gigabytes.
    const in_range kWidths(1, 65536), kBatch(1, 65536), kReplay(1, 1000000);
    using C = Stage1Config;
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
        field("prior_validity_flags", &C::prior_validity_flags,
              "every prior's validity flags: keep (ours) or drop (the paper's zero padding alone; "
              "outside the attention mask's support)",
              one_of{"keep", "drop"}),
        field("policy_validity_flags", &C::policy_validity_flags,
              "pi^H's and pi^L's validity flags: keep (ours) or drop (the paper's zero padding "
              "alone: multiplied by 0)",
              one_of{"keep", "drop"}),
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

/// The named presets ("paper", "quick", "smoke") for any environment: the paper's values and the
/// sizes and budgets of its CorridorMaze column (24-step episodes, pi^H's history depth 24; set
/// high_depth to your policy's). The toolkit's environments take theirs from
/// apes::paper::stage1_preset(name, env) (paper/presets.hpp). Throws apes::Error for another name.
inline Stage1Config stage1_preset(std::string_view name) {
  Stage1Config c;  // the paper's values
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
    return c;
  }
  throw Error(
      "unknown stage 1 preset '" + std::string(name) + "'; valid presets: paper, quick, smoke",
      "stage1 preset");
}

}  // namespace apes

namespace apes::io {
APES_IO_PRECOMPILED_CONFIG(::apes::Stage1Config)
}  // namespace apes::io
