// apes::Rng: a small explicit random generator (xoshiro256** seeded through SplitMix64).
//
// No global state: every function that draws takes an Rng&. Everything except normal() is
// constexpr, so an expert episode of CorridorMaze can run inside a static_assert.
// Independent streams: Rng(seed, stream) for the stream-th stream of one seed, or split(),
// which derives a child generator and advances the parent.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>

#include "apes/core/error.hpp"
#include "apes/core/math.hpp"

namespace apes {

class Rng {
 public:
  using result_type = std::uint64_t;

  constexpr explicit Rng(std::uint64_t seed = 0, std::uint64_t stream = 0) {
    // Streams of one seed are decorrelated by hashing (seed, stream) before expanding.
    std::uint64_t x = splitmix(seed) ^ splitmix(stream + 0x632be59bd9b4e019ULL);
    for (auto& word : s_) word = splitmix_next(x);
  }

  static constexpr result_type min() { return 0; }
  static constexpr result_type max() { return std::numeric_limits<result_type>::max(); }
  constexpr result_type operator()() { return next(); }

  constexpr std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  /// Uniform in [0, 1) with 53 random bits.
  constexpr double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  constexpr double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

  /// Uniform integer in [0, n), unbiased (rejection of the short final block).
  constexpr std::uint64_t below(std::uint64_t n) {
    if (n == 0) throw Error("Rng::below needs n > 0");
    const std::uint64_t threshold = (0 - n) % n;
    for (;;) {
      const std::uint64_t r = next();
      if (r >= threshold) return r % n;
    }
  }

  /// Index drawn from unnormalised non-negative weights.
  template <class S>
  constexpr std::size_t categorical(std::span<const S> weights) {
    double total = 0;
    for (S w : weights) total += static_cast<double>(w);
    if (!(total > 0)) throw Error("Rng::categorical needs weights with a positive sum");
    double u = uniform() * total;
    for (std::size_t i = 0; i < weights.size(); ++i) {
      u -= static_cast<double>(weights[i]);
      if (u < 0) return i;
    }
    // Rounding left u >= 0: return the last index with positive weight.
    for (std::size_t i = weights.size(); i-- > 0;)
      if (weights[i] > 0) return i;
    return weights.size() - 1;
  }

  /// Standard normal (Marsaglia's polar method; the second value of each pair is kept for the
  /// next call). It needs only a logarithm and a square root, and the logarithm is apes's own
  /// (apes/core/math.hpp), so a seed gives the same normals on every CPU and C library; the
  /// sine and cosine of Box-Muller would come from libm.
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u = 0, v = 0, s = 0;
    do {
      u = 2.0 * uniform() - 1.0;
      v = 2.0 * uniform() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * math::log(s) / s);
    spare_ = v * f;
    has_spare_ = true;
    return u * f;
  }
  double normal(double mean, double stddev) { return mean + stddev * normal(); }

  /// A child generator independent of this one; advances this generator.
  constexpr Rng split() {
    const std::uint64_t a = next();
    const std::uint64_t b = next();
    return Rng(a, b);
  }

  constexpr bool operator==(const Rng&) const = default;

  /// The whole state, for checkpoints: from_state(state()) continues exactly where this
  /// generator is (including the spare normal of the polar method).
  struct State {
    std::array<std::uint64_t, 4> words{};
    double spare = 0;
    bool has_spare = false;
  };
  constexpr State state() const { return {{s_[0], s_[1], s_[2], s_[3]}, spare_, has_spare_}; }
  static constexpr Rng from_state(const State& st) {
    Rng r;
    for (std::size_t i = 0; i < 4; ++i) r.s_[i] = st.words[i];
    r.spare_ = st.spare;
    r.has_spare_ = st.has_spare;
    return r;
  }

 private:
  static constexpr std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  static constexpr std::uint64_t splitmix_next(std::uint64_t& x) {
    x += 0x9e3779b97f4a7c15ULL;
    return splitmix(x);
  }
  static constexpr std::uint64_t splitmix(std::uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }

  std::uint64_t s_[4]{};
  double spare_ = 0;
  bool has_spare_ = false;
};

}  // namespace apes
