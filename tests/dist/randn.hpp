// A matrix of standard normal draws (times `scale`) for the distribution tests.
#pragma once

#include "apes/core.hpp"

namespace apes::test {

inline Matrix<double> randn(Index r, Index c, Rng& rng, double scale = 1.0) {
  Matrix<double> m(r, c);
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = scale * rng.normal();
  return m;
}

}  // namespace apes::test
