// Information gating functions (section 3, figure 1): what part of the full input x_k = (x, k)
// a module may see. Each IGF is an empty tag type; igf::Input<G, E> says, for an environment E,
// how many values the module receives (size), what each value holds (layout(), one
// apes::InputDim per dimension) and how to write them for step t of a stored episode into a row
// (write(), allocation-free).
//
//   Full<D>        pi^H's input: the history x_{t-D:t} (apes::History<E, D>, with_task view)
//                  followed by the task features k. D is pi^H's history depth (appendix D,
//                  table "Behavioural Cloning Setup": 24 on CorridorMaze, 5 on Stack).
//   State          the proprioceptive observation s_t only (pi^L, APES-S's prior).
//   History<N>     x_{t-N:t}: the last N proprioceptive observations and the last N actions,
//                  each action with its validity flag (apes::History<E, N>, proprioceptive
//                  view; see env/history.hpp for the padding scheme).
//   Attention<B>   B's input under a learnt soft mask (section 4, eq. 3); the mask itself is a
//                  parameter of the module (igf/mask.hpp), so Input<Attention<B>, E> is B's.
//   None           no input: the module is a learnt input-free distribution.
//
// Hard IGFs are the paper's fixed masks m in {0, 1}^dim: their entropy, reported in log10 units as
// in Table 4, is log10 of the number of dimensions they keep.
//
// Reused modules (priors, pi^L) must not see the task id (appendix D.1): igf::Reusable<G> is
// false for Full and Attention<Full>.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "apes/core/error.hpp"
#include "apes/core/math.hpp"
#include "apes/core/types.hpp"
#include "apes/env/concepts.hpp"
#include "apes/env/history.hpp"

namespace apes::igf {

/// No input (a learnt input-free distribution).
struct None {};
/// The proprioceptive observation s_t.
struct State {};
/// x_{t-N:t}, proprioceptive (no task id, no exteroceptive dimensions).
template <std::size_t N>
requires(N >= 1) struct History {
  static constexpr std::size_t depth = N;
};
/// The full history of depth D and the task features (pi^H only).
template <std::size_t D = 24>
requires(D >= 1) struct Full {
  static constexpr std::size_t depth = D;
};

namespace detail {
template <class G>
struct is_history : std::false_type {};
template <std::size_t N>
struct is_history<History<N>> : std::true_type {};
template <class G>
struct is_full : std::false_type {};
template <std::size_t D>
struct is_full<Full<D>> : std::true_type {};
}  // namespace detail

/// An IGF a learnt mask can be put over: one with at least one input dimension and no mask yet.
template <class B>
concept Maskable =
    std::same_as<B, State> || detail::is_history<B>::value || detail::is_full<B>::value;

/// A learnt soft mask over Base's flattened dimensions (APES, section 4).
/// Attention<None> or Attention<Attention<...>> do not satisfy the constraint (compile error).
template <Maskable Base>
struct Attention {
  using base = Base;
};

namespace detail {
template <class G>
struct is_attention : std::false_type {};
template <class B>
struct is_attention<Attention<B>> : std::true_type {};
template <class G>
struct base_of {
  using type = G;
};
template <class B>
struct base_of<Attention<B>> {
  using type = B;
};
}  // namespace detail

/// Whether G is an information gating function.
template <class G>
concept Igf = std::same_as<G, None> || Maskable<G> || detail::is_attention<G>::value;

/// G with a learnt mask.
template <class G>
concept Attentive = detail::is_attention<G>::value;

/// The hard IGF under G's mask (G itself when G has none).
template <Igf G>
using base_t = typename detail::base_of<G>::type;

/// Whether a module with IGF G sees the task features.
template <Igf G>
inline constexpr bool sees_task_v = detail::is_full<base_t<G>>::value;

/// An IGF for reused modules (priors, pi^L): no task id (appendix D.1).
template <class G>
concept Reusable = Igf<G> && !sees_task_v<G>;

/// An IGF with at least one input value.
template <class G>
concept HasInput = Igf<G> && !std::same_as<G, None>;

// --- Input<G, E>: size, layout and writing ---------------------------------------------------

template <class G, class E>
struct Input;

template <Environment E>
struct Input<None, E> {
  static constexpr std::size_t size = 0;
  static constexpr std::array<InputDim, 0> layout() { return {}; }
  static constexpr void write(std::size_t, std::span<const typename E::Observation>,
                              std::span<const typename E::Action>,
                              const std::array<Real, task_dim_v<E>>&, std::span<Real>) {}
};

template <Environment E>
struct Input<State, E> {
  static constexpr std::size_t size = proprioceptive_count_v<E>;
  static constexpr std::array<InputDim, size> layout() {
    std::array<InputDim, size> out{};
    const auto idx = proprioceptive_indices<E>();
    for (std::size_t i = 0; i < size; ++i)
      out[i] = {InputPart::observation, static_cast<std::uint16_t>(idx[i]), 0};
    return out;
  }
  /// s_t's proprioceptive dimensions; needs t < obs.size().
  static constexpr void write(std::size_t t, std::span<const typename E::Observation> obs,
                              std::span<const typename E::Action>,
                              const std::array<Real, task_dim_v<E>>&, std::span<Real> out) {
    if (t >= obs.size()) throw Error("igf::State::write needs t < observations", "igf::State");
    constexpr auto idx = proprioceptive_indices<E>();
    for (std::size_t i = 0; i < size; ++i) out[i] = obs[t][idx[i]];
  }
};

template <Environment E, std::size_t N>
struct Input<History<N>, E> {
  using Tiling = apes::History<E, N>;
  static constexpr HistoryView view = HistoryView::proprioceptive;
  static constexpr std::size_t size = Tiling::template size<view>;
  static constexpr auto layout() { return Tiling::template layout<view>(); }
  static constexpr void write(std::size_t t, std::span<const typename E::Observation> obs,
                              std::span<const typename E::Action> actions,
                              const std::array<Real, task_dim_v<E>>&, std::span<Real> out) {
    Tiling::template write_at<view>(t, obs, actions, std::span<Real, size>(out.data(), size));
  }
};

template <Environment E, std::size_t D>
struct Input<Full<D>, E> {
  using Tiling = apes::History<E, D>;
  static constexpr HistoryView view = HistoryView::with_task;
  static constexpr std::size_t size = Tiling::template size<view>;
  static constexpr auto layout() { return Tiling::template layout<view>(); }
  static constexpr void write(std::size_t t, std::span<const typename E::Observation> obs,
                              std::span<const typename E::Action> actions,
                              const std::array<Real, task_dim_v<E>>& task, std::span<Real> out) {
    Tiling::template write_at<view>(t, obs, actions, std::span<Real, size>(out.data(), size), task);
  }
};

/// The raw input of an attentive IGF is its base's; the module applies the mask.
template <Environment E, class B>
struct Input<Attention<B>, E> : Input<B, E> {};

/// Number of input values of IGF G on environment E.
template <Igf G, Environment E>
inline constexpr std::size_t input_size_v = Input<G, E>::size;

/// Entropy of a hard mask in log10 units (Table 4): log10 of the number of dimensions kept.
template <Igf G, Environment E>
requires(!Attentive<G>) inline double hard_mask_entropy_log10() {
  return input_size_v<G, E> == 0
             ? 0.0
             : math::log(static_cast<double>(input_size_v<G, E>)) / math::log(10.0);
}

namespace detail {
/// prefix + n, formatted into a buffer (GCC 12 warns -Wrestrict, a false positive, on
/// `"h" + std::to_string(n)` and on assigning short literals to a std::string at -O3).
inline std::string tagged(const char* prefix, std::size_t n, const char* suffix = "") {
  char buf[64];
  const int len = std::snprintf(buf, sizeof buf, "%s%zu%s", prefix, n, suffix);
  return std::string(buf, static_cast<std::size_t>(len > 0 ? len : 0));
}
}  // namespace detail

/// A short human-readable name: "none", "s", "h20", "full24", "attention(h20)".
template <Igf G>
std::string name() {
  if constexpr (std::same_as<G, None>) {
    return std::string("none");
  } else if constexpr (std::same_as<G, State>) {
    return std::string("s");
  } else if constexpr (detail::is_history<G>::value) {
    return detail::tagged("h", G::depth);
  } else if constexpr (detail::is_full<G>::value) {
    return detail::tagged("full", G::depth);
  } else {
    using B = typename G::base;
    if constexpr (std::same_as<B, State>) {
      return std::string("attention(s)");
    } else {
      return detail::tagged(detail::is_history<B>::value ? "attention(h" : "attention(full",
                            B::depth, ")");
    }
  }
}

/// An environment that states the largest |s_i| each observation dimension takes
/// (`static constexpr Observation observation_scale`), for igf::input_scale.
template <class E>
concept ScaledObservations = Environment<E> && requires {
  { E::observation_scale } -> std::convertible_to<typename E::Observation>;
};

/// A fixed per-dimension factor that brings G's input on E to the same scale, from the layout
/// alone (no data): 1 / observation_scale[c] for s_c, 1 / max(|low_c|, |high_c|) of the action
/// box for a_c, 1 for validity flags and task features. An option before the mask (what the mask
/// sees: docs/fidelity.md); needs E to state its observation scale.
template <Igf G, ScaledObservations E>
std::array<Real, input_size_v<G, E>> input_scale() {
  std::array<Real, input_size_v<G, E>> out{};
  const auto dims = Input<G, E>::layout();
  for (std::size_t i = 0; i < out.size(); ++i) {
    const InputDim& d = dims[i];
    Real bound = 1;
    if (d.part == InputPart::observation) bound = E::observation_scale[d.component];
    if (d.part == InputPart::action)
      bound = std::max(std::abs(E::action_low[d.component]), std::abs(E::action_high[d.component]));
    if (!(bound > 0)) throw Error("igf::input_scale: a dimension's scale is not positive", name<G>());
    out[i] = Real(1) / bound;
  }
  return out;
}

/// The columns of G's input on E that hold validity flags, in order (empty when there are none):
/// what `validity_flags` / `policy_validity_flags` "drop" zero (docs/fidelity.md section 9).
template <Igf G, Environment E>
std::vector<Index> validity_columns() {
  std::vector<Index> out;
  if constexpr ((input_size_v<G, E>) > 0) {
    const auto dims = Input<G, E>::layout();
    for (std::size_t j = 0; j < dims.size(); ++j)
      if (dims[j].part == InputPart::valid) out.push_back(static_cast<Index>(j));
  }
  return out;
}

}  // namespace apes::igf
