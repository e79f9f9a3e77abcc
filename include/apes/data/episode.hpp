// apes::data::Episode: one whole stored episode of stage 1's collection (appendix A, algorithm
// "collect"): the observations s_0 .. s_T, the actions actually executed a_0 .. a_{T-1} (they
// form the history every module sees), the expert's action for every step (the behavioural
// cloning target, stored even when pi acted: DAgger) and the task features.
//
// Stage 2 (appendix A.3) stores what Retrace needs as well: the reward of every step, the
// behaviour policy's log-density log mu(a_t | x_t) at collection, and whether the episode ended in
// a terminal state (else it was truncated by the time limit). Its `targets` are the executed
// actions themselves (the batch turns them into pre-squash values).
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "apes/core/types.hpp"
#include "apes/env/concepts.hpp"

namespace apes::data {

template <Environment E>
struct Episode {
  using Observation = typename E::Observation;
  using Action = typename E::Action;

  std::vector<Observation> observations;  // s_0 .. s_T (T + 1 entries)
  std::vector<Action> actions;            // executed a_0 .. a_{T-1}
  std::vector<Action> targets;            // the expert's action at s_0 .. s_{T-1}
  std::vector<Real> rewards;              // r_0 .. r_{T-1} (stage 2)
  std::vector<Real> log_mu;               // log mu(a_t | x_t) of the behaviour policy (stage 2)
  bool terminated = false;                // ended in a terminal state (else truncated)
  std::array<Real, task_dim_v<E>> task{};
  int task_id = -1;
  double ret = 0;
  bool success = false;

  std::size_t length() const { return actions.size(); }
  /// Empties the episode, keeping its storage.
  void clear() {
    observations.clear();
    actions.clear();
    targets.clear();
    rewards.clear();
    log_mu.clear();
    terminated = false;
    task = {};
    task_id = -1;
    ret = 0;
    success = false;
  }
  /// Storage for `horizon` steps (so that recording allocates nothing).
  void reserve(std::size_t horizon) {
    observations.reserve(horizon + 1);
    actions.reserve(horizon);
    targets.reserve(horizon);
    rewards.reserve(horizon);
    log_mu.reserve(horizon);
  }
};

}  // namespace apes::data
