// The paper's presets for the toolkit's environments and transfer tasks: what appendix D's tables
// give CorridorMaze ("corridor": sparse-2, semi-sparse-4) and Stack ("stack": blocks-4), on top of
// the environment-free presets of algo/ (stage1_preset(name), stage2_preset(name, task, values)).
// The paper layer is the one place that knows the toolkit's environments and tasks by name; an
// environment of your own needs nothing here (docs/environments.md, "Both stages on your own
// environment").
//
//   apes::Stage1Config bc = apes::paper::stage1_preset("quick", "stack");
//   apes::Stage2Config rl = apes::paper::stage2_preset("quick", "semi-sparse-4");
//   if (auto problem = apes::paper::stage1_problem(bc, "stack")) ...  // before training
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "apes/algo/stage1_config.hpp"
#include "apes/algo/stage2_config.hpp"
#include "apes/core/error.hpp"

namespace apes::paper {

/// pi^H's history depth on CorridorMaze and on Stack (appendix D, table "Behavioural Cloning
/// Setup"); the command's trainers are compiled for these depths.
inline constexpr std::size_t kCorridorDepth = 24;
inline constexpr std::size_t kStackDepth = 5;

/// pi^H's compiled depth on `env` ("corridor" or "stack"), or nothing for another name.
inline std::optional<std::int64_t> compiled_depth(std::string_view env) {
  if (env == "corridor") return static_cast<std::int64_t>(kCorridorDepth);
  if (env == "stack") return static_cast<std::int64_t>(kStackDepth);
  return std::nullopt;
}

/// Stage 1's named presets ("paper", "quick", "smoke") on `env` ("corridor" or "stack"):
/// algo's stage1_preset(name) (the CorridorMaze column) with Stack's depth and episode counts on
/// "stack". Throws apes::Error for another environment or preset name.
inline Stage1Config stage1_preset(std::string_view name, std::string_view env) {
  const std::optional<std::int64_t> depth = compiled_depth(env);
  if (!depth)
    throw Error("no stage 1 presets for environment '" + std::string(env) +
                    "'; environments with presets: corridor, stack",
                "stage1 preset");
  Stage1Config c = apes::stage1_preset(name);
  c.high_depth = *depth;  // CorridorMaze's is the generic preset's already
  // CorridorMaze's networks see the paper's zero padding alone, without the validity flags: the
  // priors since docs/fidelity.md section 8, pi^H and pi^L since section 9 (the rules declared
  // before their runs kept the paper's reading).
  if (env == "corridor") c.prior_validity_flags = c.policy_validity_flags = "drop";
  if (env == "stack") {
    // Appendix D, table "Behavioural Cloning Setup" (Stack column), section 5.1: pi^H's depth 5,
    // 17,500 episodes of the two-block source tasks (35 steps each).
    if (name == "paper") {
      c.episodes = 17500;
      c.replay_capacity = 17500;
    } else if (name == "quick") {
      // docs/stack.md, "The stage-1 clone per source task": at 2,500 episodes (4,936 updates)
      // the deterministic clone solved 0-2 of the six source tasks a seed; at 7,500 (14,936
      // updates, about 13 minutes of one core) it solves all six, as issue 30 section 2 asks.
      c.episodes = 7500;
      c.replay_capacity = 7500;
    } else {  // smoke: a Stack episode costs about 20 corridor episodes: fewer, for seconds
      c.episodes = 40;
      c.warmup_episodes = 8;
      c.batch_episodes = 4;
      c.replay_capacity = 40;
      c.kl_eval_episodes = 8;
      c.log_every = 8;
      c.checkpoint_every = 8;
    }
  }
  return c;
}

/// What `c` cannot do on `env` that Stage1Config::validate() cannot know: pi^H's depth must be the
/// command's compile-time depth there (24 on "corridor", 5 on "stack"), and Stack states no
/// observation bounds for prior_input_scale "layout". validate()'s problems first; another
/// environment is a problem too (the command's trainers exist for these two only).
inline std::optional<std::string> stage1_problem(const Stage1Config& c, std::string_view env) {
  if (auto problem = c.validate()) return problem;
  const std::optional<std::int64_t> compiled = compiled_depth(env);
  if (!compiled)
    return "no compiled depth for environment '" + std::string(env) +
           "'; environments with presets: corridor, stack";
  const std::int64_t depth = *compiled;
  if (env == "stack" && c.prior_input_scale == "layout")
    return "prior_input_scale layout needs the environment's observation bounds, which stack "
           "does not state";
  if (c.high_depth != depth)
    return "high_depth is compile-time on " + std::string(env) + " (igf::Full<" +
           std::to_string(depth) + ">) and must be " + std::to_string(depth);
  return std::nullopt;
}

/// A transfer task's values in the appendix table ("Reinforcement Learning Setup"): sparse-2's
/// (the defaults), semi-sparse-4's and blocks-4's; any other name gets sparse-2's.
inline Stage2TaskValues stage2_task_values(std::string_view task) {
  Stage2TaskValues v;
  if (task == "semi-sparse-4") {
    v.q_lr = 3e-5;
    v.beta_0 = 1e-1;
    v.beta_u = 0;
  } else if (task == "blocks-4") {
    v.q_lr = 3e-5;
    v.beta_0 = 5e-2;
    v.beta_u = 5e-4;
  }
  return v;
}

/// Stage 2's named presets ("paper", "quick", "smoke") for `task`: algo's stage2_preset with the
/// task's values (stage2_task_values) and, on blocks-4, the quick preset's budget for Stack's
/// 65-step episodes. `with_prior` as there. Throws apes::Error for another preset name or an
/// empty task.
inline Stage2Config stage2_preset(std::string_view name, std::string_view task,
                                  bool with_prior = true) {
  Stage2Config c = apes::stage2_preset(name, task, stage2_task_values(task), with_prior);
  // CorridorMaze's tasks: stage 2's new policy and critic see the paper's zero padding alone
  // (docs/fidelity.md section 9). Stack's keep the flags.
  if (task == "sparse-2" || task == "semi-sparse-4") c.validity_flags = "drop";
  if (name == "quick" && task == "blocks-4") {
    // docs/stack.md: the paper's 1.5e5 env steps (issue 30 section 3), with four update rounds
    // per 65-step episode (one every 16 env steps): about 5 minutes of one core a run.
    c.env_steps = 150000;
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

}  // namespace apes::paper
