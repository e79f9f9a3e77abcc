// What the stage trainers need to save their whole training state and to stop on a numerical
// fault.
//
// A training-state checkpoint holds everything a run needs to continue bit-identically: every
// network's parameters (online and target), every Adam optimiser's moments and step count, every
// Rng state, the replay's episodes, the counters and the statistics so far. Trainers write it
// through any writer with add_parameters / add_json / add_bytes and read it back through any
// reader with load_parameters / read_json / read_bytes: io::CheckpointWriter and io::Checkpoint
// (io/checkpoint.hpp) are the ones apes uses; io is a later layer, so the trainers see only
// these concepts.
//
// The pieces here: an Rng's state as JSON, an Adam optimiser's moments as a parameter entry (its
// step count goes into the trainer's JSON), a whole-episode replay as little-endian bytes, and
// (from algo/fault.hpp) check_finite, which stops training with an apes::Error naming the module,
// the loss and the step when a loss or a gradient norm is not finite.
#pragma once

#include <array>
#include <bit>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "apes/algo/fault.hpp"
#include "apes/core/error.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/data/episode.hpp"
#include "apes/data/replay.hpp"
#include "apes/nn/adam.hpp"
#include "apes/nn/parameter.hpp"

namespace apes::algo {

/// Where a trainer writes its state (io::CheckpointWriter).
template <class W>
concept StateWriter = requires(W& w, std::string_view name, const nn::ParameterList<Real>& params,
                               const nlohmann::json& json, std::span<const std::uint8_t> bytes) {
  w.add_parameters(name, params, json);
  w.add_json(name, json);
  w.add_bytes(name, bytes);
};

/// Where a trainer reads its state back (io::Checkpoint).
template <class C>
concept StateReader = requires(const C& c, std::string_view name, nn::ParameterList<Real>& params) {
  c.load_parameters(name, params);
  { c.read_json(name) } -> std::convertible_to<nlohmann::json>;
  { c.read_bytes(name) } -> std::convertible_to<std::vector<std::uint8_t>>;
};

// --- exact numbers ------------------------------------------------------------------------------

/// A double as its bit pattern (exact, NaN and infinities included) and back.
inline nlohmann::json exact(double x) { return std::bit_cast<std::uint64_t>(x); }
inline double exact_double(const nlohmann::json& j) {
  return std::bit_cast<double>(j.get<std::uint64_t>());
}

// --- Rng ----------------------------------------------------------------------------------------

inline nlohmann::json rng_to_json(const Rng& rng) {
  const Rng::State s = rng.state();
  return {{"words", s.words},
          {"spare_bits", std::bit_cast<std::uint64_t>(s.spare)},
          {"has_spare", s.has_spare}};
}

inline Rng rng_from_json(const nlohmann::json& j, std::string_view where) {
  try {
    Rng::State s;
    s.words = j.at("words").get<std::array<std::uint64_t, 4>>();
    s.spare = std::bit_cast<double>(j.at("spare_bits").get<std::uint64_t>());
    s.has_spare = j.at("has_spare").get<bool>();
    return Rng::from_state(s);
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("a saved random generator state is malformed: ") + e.what(), where);
  }
}

// --- Adam ---------------------------------------------------------------------------------------

namespace detail {
/// Parameters named "<param>.m" and "<param>.v", shaped as `params` (the optimiser's list).
template <class S>
std::vector<nn::Parameter<S>> moment_slots(const nn::ParameterList<S>& params) {
  std::vector<nn::Parameter<S>> out;
  out.reserve(2 * params.size());
  for (const auto* p : params) out.emplace_back(p->name + ".m", p->rows(), p->cols());
  for (const auto* p : params) out.emplace_back(p->name + ".v", p->rows(), p->cols());
  return out;
}
template <class S>
nn::ParameterList<S> pointers(std::vector<nn::Parameter<S>>& v) {
  nn::ParameterList<S> out;
  for (auto& p : v) out.push_back(&p);
  return out;
}
}  // namespace detail

/// Writes `opt`'s moments as entry `name` (after its first step) and its step count into
/// state[name]. `params` is the list `opt` steps.
template <StateWriter W, class S>
void save_adam(W& w, const std::string& name, const nn::Adam<S>& opt,
               const nn::ParameterList<S>& params, nlohmann::json& state) {
  state[name] = opt.steps();
  if (opt.steps() == 0) return;
  check(opt.first_moments().size() == params.size(),
        "save_adam: the optimiser steps another parameter list");
  auto slots = detail::moment_slots(params);
  for (std::size_t i = 0; i < params.size(); ++i) {
    slots[i].value = opt.first_moments()[i];
    slots[params.size() + i].value = opt.second_moments()[i];
  }
  w.add_parameters(name, detail::pointers(slots), nlohmann::json{{"adam_steps", opt.steps()}});
}

/// Restores what save_adam wrote (shapes are checked against `params`).
template <StateReader C, class S>
void load_adam(const C& ck, const std::string& name, nn::Adam<S>& opt,
               const nn::ParameterList<S>& params, const nlohmann::json& state) {
  const auto steps = state.at(name).template get<std::int64_t>();
  if (steps == 0) {
    opt.restore(0, {}, {});
    return;
  }
  auto slots = detail::moment_slots(params);
  auto ptrs = detail::pointers(slots);
  ck.load_parameters(name, ptrs);
  std::vector<Matrix<S>> m, v;
  for (std::size_t i = 0; i < params.size(); ++i) {
    m.push_back(std::move(slots[i].value));
    v.push_back(std::move(slots[params.size() + i].value));
  }
  opt.restore(steps, std::move(m), std::move(v));
}

// --- replay -------------------------------------------------------------------------------------

namespace detail {

inline constexpr char kReplayMagic[8] = {'a', 'p', 'e', 's', 'r', 'p', 'l', '1'};

class ByteWriter {
 public:
  template <class T>
  void put(T v) {
    static_assert(std::is_arithmetic_v<T>);
    using U = std::conditional_t<sizeof(T) == 1, std::uint8_t,
                                 std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>;
    static_assert(sizeof(T) == sizeof(U));
    const U bits = std::bit_cast<U>(v);
    for (std::size_t k = 0; k < sizeof(U); ++k) bytes_.push_back(std::uint8_t(bits >> (8 * k)));
  }
  template <class T, std::size_t N>
  void put(const std::array<T, N>& a) {
    for (const T& x : a) put(x);
  }
  std::vector<std::uint8_t>& bytes() { return bytes_; }

 private:
  std::vector<std::uint8_t> bytes_;
};

class ByteReader {
 public:
  ByteReader(std::span<const std::uint8_t> bytes, std::string_view where)
      : bytes_(bytes), where_(where) {}
  template <class T>
  T get() {
    using U = std::conditional_t<sizeof(T) == 1, std::uint8_t,
                                 std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>;
    if (bytes_.size() - pos_ < sizeof(U))
      throw Error("a saved replay ends early (truncated or corrupt)", where_);
    U bits = 0;
    for (std::size_t k = 0; k < sizeof(U); ++k) bits |= U(bytes_[pos_ + k]) << (8 * k);
    pos_ += sizeof(U);
    return std::bit_cast<T>(bits);
  }
  template <class T, std::size_t N>
  void get(std::array<T, N>& a) {
    for (T& x : a) x = get<T>();
  }
  /// A count no larger than `limit` (else the data is corrupt).
  std::uint64_t count(std::uint64_t limit) {
    const auto n = get<std::uint64_t>();
    if (n > limit) throw Error("a saved replay holds an impossible count (corrupt)", where_);
    return n;
  }
  bool done() const { return pos_ == bytes_.size(); }

 private:
  std::span<const std::uint8_t> bytes_;
  std::size_t pos_ = 0;
  std::string where_;
};

}  // namespace detail

/// The replay's episodes (bit-exact), slot order and counters as bytes.
template <Environment E>
std::vector<std::uint8_t> replay_to_bytes(const data::EpisodeReplay<E>& replay) {
  detail::ByteWriter w;
  for (char c : detail::kReplayMagic) w.put(static_cast<std::uint8_t>(c));
  w.put(std::uint64_t(E::obs_dim));
  w.put(std::uint64_t(E::action_dim));
  w.put(std::uint64_t(task_dim_v<E>));
  w.put(std::uint64_t(replay.capacity()));
  w.put(std::uint64_t(replay.size()));
  w.put(std::uint64_t(replay.next_slot()));
  w.put(std::uint64_t(replay.added()));
  for (std::size_t i = 0; i < replay.size(); ++i) {
    const data::Episode<E>& ep = replay[i];
    w.put(std::uint64_t(ep.length()));
    w.put(std::uint64_t(ep.rewards.size()));
    w.put(std::uint64_t(ep.log_mu.size()));
    for (const auto& o : ep.observations) w.put(o);
    for (const auto& a : ep.actions) w.put(a);
    for (const auto& a : ep.targets) w.put(a);
    for (Real r : ep.rewards) w.put(r);
    for (Real l : ep.log_mu) w.put(l);
    w.put(std::uint8_t(ep.terminated));
    w.put(ep.task);
    w.put(std::int64_t(ep.task_id));
    w.put(ep.ret);
    w.put(std::uint8_t(ep.success));
  }
  return std::move(w.bytes());
}

/// Restores a replay written by replay_to_bytes into `replay` (same environment and capacity).
/// `where` names the source in errors. On error `replay` is unchanged.
template <Environment E>
void replay_from_bytes(std::span<const std::uint8_t> bytes, data::EpisodeReplay<E>& replay,
                       std::string_view where) {
  detail::ByteReader r(bytes, where);
  for (char c : detail::kReplayMagic)
    if (r.get<std::uint8_t>() != static_cast<std::uint8_t>(c))
      throw Error("not a saved replay (wrong magic bytes)", where);
  if (r.get<std::uint64_t>() != E::obs_dim || r.get<std::uint64_t>() != E::action_dim ||
      r.get<std::uint64_t>() != task_dim_v<E>)
    throw Error("the saved replay is of an environment with other sizes", where);
  if (r.get<std::uint64_t>() != replay.capacity())
    throw Error("the saved replay has another capacity (replay_capacity changed)", where);
  const std::size_t n = r.count(replay.capacity());
  const std::size_t next = r.count(replay.capacity());
  const std::size_t added = r.get<std::uint64_t>();
  constexpr std::uint64_t kMaxLength = 1u << 24;
  std::vector<data::Episode<E>> episodes(n);
  for (auto& ep : episodes) {
    const std::size_t T = r.count(kMaxLength);
    const std::size_t nr = r.count(T), nl = r.count(T);
    ep.observations.resize(T + 1);
    ep.actions.resize(T);
    ep.targets.resize(T);
    ep.rewards.resize(nr);
    ep.log_mu.resize(nl);
    for (auto& o : ep.observations) r.get(o);
    for (auto& a : ep.actions) r.get(a);
    for (auto& a : ep.targets) r.get(a);
    for (Real& x : ep.rewards) x = r.get<Real>();
    for (Real& x : ep.log_mu) x = r.get<Real>();
    ep.terminated = r.get<std::uint8_t>() != 0;
    r.get(ep.task);
    ep.task_id = static_cast<int>(r.get<std::int64_t>());
    ep.ret = r.get<double>();
    ep.success = r.get<std::uint8_t>() != 0;
  }
  if (!r.done()) throw Error("a saved replay has bytes after its last episode (corrupt)", where);
  replay.restore(std::move(episodes), next, added);
}

}  // namespace apes::algo
