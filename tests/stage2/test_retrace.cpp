#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "apes/algo/retrace.hpp"
#include "apes/core/rng.hpp"

using apes::Index;
using apes::Matrix;
using apes::algo::retrace_targets;
using apes::algo::RetraceInputs;
using Md = Matrix<double>;

namespace {

// Two episodes in a 3-step batch: row 0 has 3 steps, row 1 has 2 (column 2 is padding holding
// garbage that must not leak into the targets).
struct Example {
  Md reward{2, 3}, q{2, 3}, value{2, 4}, log_ratio{2, 3};
  std::vector<Index> length{3, 2};
  bool terminated[2] = {false, false};
  Example() {
    reward << 1, 2, 3, 1, 1, 999;
    q << 10, 20, 30, 5, 5, 999;
    value << 11, 21, 31, 41, 0, 4, 7, 999;
    log_ratio << 0, std::log(0.5), std::log(2.0), 0, 0, 999;
  }
  RetraceInputs<double> inputs() const {
    return {reward, q, value, log_ratio, length, std::span<const bool>(terminated, 2)};
  }
};

}  // namespace

TEST_CASE("Retrace targets match a hand-computed episode with truncated importance weights") {
  Example ex;
  const Md y = retrace_targets(ex.inputs(), 0.9, 1.0);
  // c = (1, 0.5, min(1, 2) = 1). Y2 = 3 + 0.9 * 41 (truncation bootstraps V(x_3)).
  CHECK(y(0, 2) == Approx(39.9));
  CHECK(y(0, 1) == Approx(2 + 0.9 * (31 - 1 * 30 + 1 * 39.9)));       // 38.81
  CHECK(y(0, 0) == Approx(1 + 0.9 * (21 - 0.5 * 20 + 0.5 * 38.81)));  // 28.3645
  CHECK(y(0, 0) == Approx(28.3645));
  // Row 1: length 2, bootstraps from value column 2, padding is 0.
  CHECK(y(1, 1) == Approx(1 + 0.9 * 7));
  CHECK(y(1, 0) == Approx(1 + 0.9 * (4 - 5 + 7.3)));
  CHECK(y(1, 2) == 0.0);
}

TEST_CASE("A terminated episode does not bootstrap its last step, a truncated one does") {
  Example ex;
  ex.terminated[0] = true;
  const Md y = retrace_targets(ex.inputs(), 0.9, 1.0);
  CHECK(y(0, 2) == Approx(3.0));
  CHECK(y(0, 1) == Approx(2 + 0.9 * (31 - 30 + 3)));
  CHECK(y(0, 0) == Approx(1 + 0.9 * (21 - 10 + 0.5 * 5.6)));
  ex.terminated[0] = false;
  const Md y2 = retrace_targets(ex.inputs(), 0.9, 1.0);
  CHECK(y2(0, 2) == Approx(3 + 0.9 * 41));
}

TEST_CASE("Retrace with lambda 0 gives one-step TD targets") {
  apes::Rng rng(3);
  const Index B = 4, T = 7;
  Md r(B, T), q(B, T), v(B, T + 1), lr(B, T);
  for (Index i = 0; i < r.size(); ++i) {
    r.data()[i] = rng.normal();
    q.data()[i] = rng.normal();
    lr.data()[i] = rng.normal();
  }
  for (Index i = 0; i < v.size(); ++i) v.data()[i] = rng.normal();
  std::vector<Index> len{7, 1, 4, 6};
  bool term[4] = {false, true, false, true};
  const Md y = retrace_targets<double>({r, q, v, lr, len, std::span<const bool>(term, 4)}, 0.95, 0);
  for (Index b = 0; b < B; ++b)
    for (Index t = 0; t < T; ++t) {
      const Index L = len[std::size_t(b)];
      if (t >= L) {
        CHECK(y(b, t) == 0.0);
      } else {
        const double g = (t == L - 1 && term[b]) ? 0.0 : 0.95;
        CHECK(y(b, t) == Approx(r(b, t) + g * v(b, t + 1)));
      }
    }
}

TEST_CASE("On-policy Retrace with lambda 1 gives the discounted return plus the bootstrap") {
  apes::Rng rng(5);
  const Index B = 3, T = 6;
  Md r(B, T), q(B, T), v(B, T + 1), lr = Md::Zero(B, T);
  for (Index i = 0; i < r.size(); ++i) {
    r.data()[i] = rng.normal();
    q.data()[i] = 10 * rng.normal();  // arbitrary critic values cancel out exactly
  }
  for (Index i = 0; i < v.size(); ++i) v.data()[i] = 10 * rng.normal();
  // A deterministic policy that took a_t: E_pi Q'(x_t, .) = Q'(x_t, a_t) on every taken step, so
  // the critic's values telescope away; only the bootstrap V(x_L) remains.
  v.leftCols(T) = q;
  std::vector<Index> len{6, 3, 5};
  for (Index b = 0; b < B; ++b) v(b, len[std::size_t(b)]) = 10 * rng.normal();
  bool term[3] = {false, false, true};
  const double gamma = 0.9;
  const Md y = retrace_targets<double>({r, q, v, lr, len, std::span<const bool>(term, 3)}, gamma, 1);
  for (Index b = 0; b < B; ++b) {
    const Index L = len[std::size_t(b)];
    for (Index t = 0; t < L; ++t) {
      double ret = 0, disc = 1;
      for (Index k = t; k < L; ++k, disc *= gamma) ret += disc * r(b, k);
      if (!term[b]) ret += disc * v(b, L);
      CHECK(y(b, t) == Approx(ret).margin(1e-9));
    }
  }
}

TEST_CASE("The validity mask keeps the first length steps of each row") {
  Md mask;
  std::vector<Index> len{2, 4};
  apes::algo::valid_mask<double>(len, 4, mask);
  CHECK(mask.row(0).sum() == 2.0);
  CHECK(mask(0, 1) == 1.0);
  CHECK(mask(0, 2) == 0.0);
  CHECK(mask.row(1).sum() == 4.0);
  std::vector<Index> bad{5};
  CHECK_THROWS(apes::algo::valid_mask<double>(bad, 4, mask));
}
