// Shared helpers for the autodiff tests: seeded random matrices and a gradcheck wrapper that
// reports where the largest error occurred.
#pragma once

#include <catch2/catch.hpp>
#include <span>

#include "apes/autodiff.hpp"
#include "apes/core.hpp"

namespace adtest {

using apes::Index;
using M = apes::Matrix<double>;
using V = apes::ad::Var<double>;
using T = apes::ad::Tape<double>;
using Leaves = std::span<const V>;

/// Entries uniform in [lo, hi).
inline M random(apes::Rng& rng, Index r, Index c, double lo = -1, double hi = 1) {
  M m(r, c);
  for (Index i = 0; i < r; ++i)
    for (Index j = 0; j < c; ++j) m(i, j) = rng.uniform(lo, hi);
  return m;
}
/// Entries with |x| in [lo, hi) and a random sign: keeps kinks (relu, clamp, min) out of reach
/// of the finite-difference step.
inline M away_from_zero(apes::Rng& rng, Index r, Index c, double lo = 0.1, double hi = 1) {
  M m = random(rng, r, c, lo, hi);
  for (Index i = 0; i < r; ++i)
    for (Index j = 0; j < c; ++j)
      if (rng.uniform() < 0.5) m(i, j) = -m(i, j);
  return m;
}

/// Runs gradcheck over `inputs`, prints the worst entry, returns its relative error.
template <class Build>
double check(Build&& build, std::initializer_list<M*> inputs) {
  const auto rep =
      apes::ad::gradcheck_report(build, std::span<M* const>(inputs.begin(), inputs.size()));
  INFO("worst entry: input " << rep.input << " (" << rep.row << ", " << rep.col << ") analytic "
                             << rep.analytic << " numeric " << rep.numeric << " over "
                             << rep.entries << " entries");
  CHECK(rep.entries > 0);
  return rep.max_rel_error;
}

constexpr double kTol = 1e-6;

}  // namespace adtest
