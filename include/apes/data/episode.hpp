// apes::data::Episode: one whole stored episode of stage 1's collection (appendix A, algorithm
// "collect"): the observations s_0 .. s_T, the actions actually executed a_0 .. a_{T-1} (they
// form the history every module sees), the expert's action for every step (the behavioural
// cloning target, stored even when pi acted: DAgger) and the task features.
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
  }
};

}  // namespace apes::data
