// apes::History<E, N>: the tiled, flattened history x_{t-N:t} fed to networks (appendix D.1:
// "we tile the inputs and flatten, to become one large input 1-dimensional array. We ensure
// the input always remains of fixed size by appropriately left padding zeros").
//
// x_{t-N:t} holds the last N observations, s_t included, and the last N actions: the
// observations s_{t-N+1}, ..., s_t and the actions a_{t-N}, ..., a_{t-1}. It is stored as N
// blocks, oldest first; block k (k = 0 newest) is
//
//     [ s_{t-k} (obs_dim values) | a_{t-k-1} (action_dim values) | valid_{t-k-1} ]
//
// Padding scheme (our decision; docs/environments.md): steps before the episode are zeros, as
// the paper says, plus one validity flag per block that is 1 when a_{t-k-1} is a real action
// and 0 when it is padding. Zeros alone are ambiguous: a = 0 is a valid CorridorMaze action
// (deeper into corridor 0) and s = 0 is the hallway. With the flag, a padded step is always
// distinguishable: the flag is 0 exactly for the blocks before and at s_0 (so s_{t-k} is real iff
// k = 0 or the flag of block k-1 is 1). On CorridorMaze, H1 is therefore 7 values: s_t (5),
// a_{t-1} (1) and its flag.
//
// Views (HistoryView):
// - full:           the N blocks above;
// - proprioceptive: the same blocks with only E's proprioceptive observation dimensions
//                   (reused modules, appendix D.1: no task id, no exteroceptive dimensions);
// - with_task:      the full blocks followed by the task features k (for pi^H and the critic).
// layout<V>() names every flattened dimension: its part (observation, action, valid, task),
// its component (the index inside s, a or k) and its lag (s_{t-lag} or a_{t-lag}).
//
// Per step (rollouts) the history is a ring of 2N blocks written twice, so push() costs one
// block and values() is a contiguous view with no copy. write_episode() writes the history of
// every step of a stored episode into rows of a preallocated matrix (batch assembly).
// Nothing allocates.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "apes/core/error.hpp"
#include "apes/core/types.hpp"
#include "apes/env/concepts.hpp"

namespace apes {

enum class InputPart : std::uint8_t { observation, action, valid, task };

/// What one flattened input dimension holds.
struct InputDim {
  InputPart part = InputPart::observation;
  std::uint16_t component = 0;  // index inside s, a or k (0 for a flag)
  std::uint16_t lag = 0;        // s_{t-lag}, a_{t-lag}, or the flag of a_{t-lag}; 0 for k
  constexpr bool operator==(const InputDim&) const = default;
};

/// "s2@t-1", "a0@t-1", "valid@t-1", "k7".
inline std::string to_string(const InputDim& d) {
  std::string s;
  switch (d.part) {
    case InputPart::observation:
      s = 's';
      break;
    case InputPart::action:
      s = 'a';
      break;
    case InputPart::valid:
      s = "valid";
      break;
    case InputPart::task:
      s = 'k';
      break;
  }
  if (d.part != InputPart::valid) s += std::to_string(d.component);
  if (d.part == InputPart::task) return s;
  s += "@t";
  if (d.lag > 0) {
    s += '-';
    s += std::to_string(d.lag);
  }
  return s;
}

enum class HistoryView : std::uint8_t { full, proprioceptive, with_task };

template <Environment E, std::size_t N>
class History {
  static_assert(N >= 1, "a history holds at least one step (N >= 1)");
  static_assert(N <= 65535, "history depth must fit the layout's lag field");

 public:
  using Observation = typename E::Observation;
  using Action = typename E::Action;
  static constexpr std::size_t depth = N;
  static constexpr std::size_t obs_dim = E::obs_dim;
  static constexpr std::size_t action_dim = E::action_dim;
  static constexpr std::size_t proprio_obs_dim = proprioceptive_count_v<E>;
  static constexpr std::size_t task_dim = task_dim_v<E>;
  /// Values per block in the full and the proprioceptive views.
  static constexpr std::size_t block = obs_dim + action_dim + 1;
  static constexpr std::size_t proprio_block = proprio_obs_dim + action_dim + 1;

  /// Number of values in view V.
  template <HistoryView V>
  static constexpr std::size_t size = V == HistoryView::full             ? N* block
                                      : V == HistoryView::proprioceptive ? N* proprio_block
                                                                         : N* block + task_dim;
  using TaskFeatures = std::array<Real, task_dim>;

  /// What every dimension of view V holds (see the file comment).
  template <HistoryView V>
  static constexpr std::array<InputDim, size<V>> layout() {
    std::array<InputDim, size<V>> out{};
    std::size_t n = 0;
    for (std::size_t b = 0; b < N; ++b) {
      const std::size_t k = N - 1 - b;  // block b holds s_{t-k}, a_{t-k-1}
      for (std::size_t i = 0; i < obs_dim; ++i) {
        if (V == HistoryView::proprioceptive && !E::proprioceptive[i]) continue;
        out[n++] = {InputPart::observation, static_cast<std::uint16_t>(i),
                    static_cast<std::uint16_t>(k)};
      }
      for (std::size_t i = 0; i < action_dim; ++i)
        out[n++] = {InputPart::action, static_cast<std::uint16_t>(i),
                    static_cast<std::uint16_t>(k + 1)};
      out[n++] = {InputPart::valid, 0, static_cast<std::uint16_t>(k + 1)};
    }
    if constexpr (V == HistoryView::with_task)
      for (std::size_t i = 0; i < task_dim; ++i)
        out[n++] = {InputPart::task, static_cast<std::uint16_t>(i), 0};
    return out;
  }

  // --- per step -----------------------------------------------------------------------------
  constexpr History() = default;
  constexpr explicit History(const Observation& s0) { reset(s0); }

  /// Starts an episode at s_0: N-1 padding blocks, then (s_0, padding action, flag 0).
  constexpr void reset(const Observation& s0) {
    for (Real& v : ring_) v = 0;
    next_ = 0;
    write_block(s0, Action{}, Real{0});
  }

  /// Appends the action a_{t-1} that was taken and the observation s_t it led to.
  constexpr void push(const Action& a, const Observation& s) { write_block(s, a, Real{1}); }

  /// The full view, oldest block first (a view into the ring, valid until the next push).
  constexpr std::span<const Real, size<HistoryView::full>> values() const {
    return std::span<const Real, size<HistoryView::full>>(ring_.data() + next_ * block,
                                                          size<HistoryView::full>);
  }

  /// Writes view V into `out`; the task features are used by the with_task view only.
  template <HistoryView V>
  constexpr void write(std::span<Real, size<V>> out, const TaskFeatures& task = {}) const {
    const std::span<const Real, size<HistoryView::full>> x = values();
    if constexpr (V == HistoryView::proprioceptive) {
      std::size_t n = 0;
      for (std::size_t b = 0; b < N; ++b) {
        const Real* src = x.data() + b * block;
        for (std::size_t i : kProprio) out[n++] = src[i];
        for (std::size_t i = obs_dim; i < block; ++i) out[n++] = src[i];
      }
    } else {
      for (std::size_t i = 0; i < size<HistoryView::full>; ++i) out[i] = x[i];
      if constexpr (V == HistoryView::with_task)
        for (std::size_t i = 0; i < task_dim; ++i) out[size<HistoryView::full> + i] = task[i];
    }
  }

  /// View V as an array (for tests and small inputs; write() avoids the copy).
  template <HistoryView V>
  constexpr std::array<Real, size<V>> get(const TaskFeatures& task = {}) const {
    std::array<Real, size<V>> out{};
    write<V>(std::span<Real, size<V>>(out), task);
    return out;
  }

  // --- whole episodes -----------------------------------------------------------------------
  /// Writes view V of the history at time t of a stored episode into `out`. `obs` holds
  /// s_0, s_1, ... and `actions` holds a_0, a_1, ...; needs t < obs.size() and t <= actions.size().
  template <HistoryView V>
  static constexpr void write_at(std::size_t t, std::span<const Observation> obs,
                                 std::span<const Action> actions, std::span<Real, size<V>> out,
                                 const TaskFeatures& task = {}) {
    if (t >= obs.size() || t > actions.size())
      throw Error("History::write_at needs t < observations and t <= actions", "History::write_at");
    std::size_t n = 0;
    for (std::size_t b = 0; b < N; ++b) {
      const std::size_t k = N - 1 - b;
      if (k > t) {  // before the episode: padding
        const std::size_t width = V == HistoryView::proprioceptive ? proprio_block : block;
        for (std::size_t i = 0; i < width; ++i) out[n++] = 0;
        continue;
      }
      const std::size_t tau = t - k;  // block holds s_tau and a_{tau-1}
      const Observation& s = obs[tau];
      if constexpr (V == HistoryView::proprioceptive) {
        for (std::size_t i : kProprio) out[n++] = s[i];
      } else {
        for (std::size_t i = 0; i < obs_dim; ++i) out[n++] = s[i];
      }
      if (tau >= 1) {
        for (std::size_t i = 0; i < action_dim; ++i) out[n++] = actions[tau - 1][i];
        out[n++] = 1;
      } else {
        for (std::size_t i = 0; i < action_dim; ++i) out[n++] = 0;
        out[n++] = 0;
      }
    }
    if constexpr (V == HistoryView::with_task)
      for (std::size_t i = 0; i < task_dim; ++i) out[n++] = task[i];
  }

  /// Writes view V of the history at every step t = 0 .. obs.size()-1 of a stored episode into
  /// rows first_row, first_row + 1, ... of `out` (which has size<V> columns).
  template <HistoryView V>
  static void write_episode(std::span<const Observation> obs, std::span<const Action> actions,
                            Eigen::Ref<MatrixR> out, Index first_row,
                            const TaskFeatures& task = {}) {
    if (out.cols() != static_cast<Index>(size<V>))
      throw Error(std::string("History::write_episode needs a matrix with ") +
                      std::to_string(size<V>) + " columns, got " + std::to_string(out.cols()),
                  "History::write_episode");
    if (first_row < 0 || first_row + static_cast<Index>(obs.size()) > out.rows())
      throw Error("History::write_episode: the episode does not fit the matrix rows",
                  "History::write_episode");
    if (!obs.empty() && actions.size() + 1 < obs.size())
      throw Error("History::write_episode needs at least observations - 1 actions",
                  "History::write_episode");
    for (std::size_t t = 0; t < obs.size(); ++t) {
      Real* row = out.row(first_row + static_cast<Index>(t)).data();
      write_at<V>(t, obs, actions, std::span<Real, size<V>>(row, size<V>), task);
    }
  }

 private:
  static constexpr std::array<std::size_t, proprio_obs_dim> kProprio = proprioceptive_indices<E>();

  constexpr void write_block(const Observation& s, const Action& a, Real valid) {
    // The block goes to slot next_ and its mirror next_ + N, so that the N blocks starting at
    // the (new) next_ are always the window, oldest first.
    for (std::size_t copy = 0; copy < 2; ++copy) {
      Real* dst = ring_.data() + (next_ + copy * N) * block;
      for (std::size_t i = 0; i < obs_dim; ++i) dst[i] = s[i];
      for (std::size_t i = 0; i < action_dim; ++i) dst[obs_dim + i] = a[i];
      dst[obs_dim + action_dim] = valid;
    }
    next_ = next_ + 1 == N ? 0 : next_ + 1;
  }

  std::array<Real, 2 * N * block> ring_{};
  std::size_t next_ = 0;  // the slot the next block goes to = the first block of the window
};

}  // namespace apes
