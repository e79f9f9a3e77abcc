// apes/core/math.hpp: one algorithm per function, whatever the element's position, and accurate.
#include <bit>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "apes/core.hpp"

namespace {

template <class S>
using MathRow = Eigen::Array<S, 1, Eigen::Dynamic>;

/// Distance in units in the last place between two finite numbers of one sign or zero.
template <class S>
long long math_ulps(S a, S b) {
  using I = std::conditional_t<sizeof(S) == 4, std::int32_t, std::int64_t>;
  auto ordered = [](S x) {
    I i;
    std::memcpy(&i, &x, sizeof(S));
    return i < 0 ? static_cast<long long>(std::numeric_limits<I>::min()) - i
                 : static_cast<long long>(i);
  };
  const long long d = ordered(a) - ordered(b);
  return d < 0 ? -d : d;
}

template <class S>
bool math_same_bits(S a, S b) {
  return std::memcmp(&a, &b, sizeof(S)) == 0;
}

template <class S>
MathRow<S> math_samples(double lo, double hi, int n, unsigned seed) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> u(lo, hi);
  MathRow<S> x(n);
  for (int i = 0; i < n; ++i) x[i] = static_cast<S>(u(g));
  return x;
}

/// Checks that every element of the vectorised expression has the bits of the scalar function
/// (the tail and the bulk of a row: n is odd), and its worst error against long double.
template <class S, class Array, class Scalar, class Ref>
long long math_check(Array array_fn, Scalar scalar_fn, Ref ref, double lo, double hi) {
  const int n = 20001;
  const MathRow<S> x = math_samples<S>(lo, hi, n, 11);
  const MathRow<S> y = array_fn(x);
  long long worst = 0;
  for (int i = 0; i < n; ++i) {
    const S s = scalar_fn(x[i]);
    if (!math_same_bits(s, y[i])) {
      FAIL_CHECK("element " << i << " (" << x[i] << "): array " << y[i] << ", scalar " << s);
      break;
    }
    worst =
        std::max(worst, math_ulps<S>(y[i], static_cast<S>(ref(static_cast<long double>(x[i])))));
  }
  return worst;
}

}  // namespace

TEMPLATE_TEST_CASE("math: every element is computed by one algorithm, within a few ULP", "", float,
                   double) {
  using S = TestType;
  namespace m = apes::math;
  const double exp_hi = std::is_same_v<S, float> ? 80 : 700;
  CHECK(math_check<S>([](const MathRow<S>& x) { return MathRow<S>(m::exp(x)); },
                      [](S v) { return m::exp(v); }, [](long double v) { return std::exp(v); },
                      -exp_hi, exp_hi) <= 2);
  CHECK(math_check<S>([](const MathRow<S>& x) { return MathRow<S>(m::log(x)); },
                      [](S v) { return m::log(v); }, [](long double v) { return std::log(v); },
                      1e-30, 1e6) <= 2);
  CHECK(math_check<S>([](const MathRow<S>& x) { return MathRow<S>(m::log1p(x)); },
                      [](S v) { return m::log1p(v); }, [](long double v) { return std::log1p(v); },
                      -0.999, 10) <= 3);
  CHECK(math_check<S>([](const MathRow<S>& x) { return MathRow<S>(m::expm1(x)); },
                      [](S v) { return m::expm1(v); }, [](long double v) { return std::expm1(v); },
                      -5, 5) <= 3);
  CHECK(math_check<S>([](const MathRow<S>& x) { return MathRow<S>(m::tanh(x)); },
                      [](S v) { return m::tanh(v); }, [](long double v) { return std::tanh(v); },
                      -12, 12) <= 8);
  CHECK(math_check<S>([](const MathRow<S>& x) { return MathRow<S>(m::tanh(x)); },
                      [](S v) { return m::tanh(v); }, [](long double v) { return std::tanh(v); },
                      -0.01, 0.01) <= 8);
  CHECK(math_check<S>([](const MathRow<S>& x) { return MathRow<S>(m::sigmoid(x)); },
                      [](S v) { return m::sigmoid(v); },
                      [](long double v) { return 1 / (1 + std::exp(-v)); }, -40, 40) <= 4);
}

TEMPLATE_TEST_CASE("math: the edges of each function's range", "", float, double) {
  using S = TestType;
  namespace m = apes::math;
  const S inf = std::numeric_limits<S>::infinity(), nan = std::numeric_limits<S>::quiet_NaN();
  CHECK(m::exp(-inf) == 0);
  CHECK(m::exp(S(-1000)) == 0);
  CHECK(m::exp(inf) == inf);
  CHECK(m::exp(S(0)) == 1);
  CHECK(std::isnan(m::exp(nan)));
  CHECK(m::log(S(0)) == -inf);
  CHECK(m::log(S(1)) == 0);
  CHECK(std::isnan(m::log(S(-1))));
  CHECK(std::isnan(m::log(nan)));
  CHECK(m::log1p(S(-1)) == -inf);
  CHECK(m::log1p(S(1e-30)) == S(1e-30));
  CHECK(m::expm1(-inf) == -1);
  CHECK(m::expm1(S(1e-30)) == S(1e-30));
  CHECK(m::tanh(inf) == 1);
  CHECK(m::tanh(-inf) == -1);
  CHECK(m::tanh(S(0)) == 0);
  CHECK(std::isnan(m::tanh(nan)));
  CHECK(m::sigmoid(-inf) == 0);
  CHECK(m::sigmoid(inf) == 1);
  CHECK(std::isnan(m::sigmoid(nan)));
  CHECK(m::softplus(S(-1000)) == 0);
  CHECK(m::softplus(S(200)) == S(200));
  CHECK(m::atanh(m::tanh(S(0.5))) == Approx(0.5).epsilon(1e-5));
}

TEST_CASE("math: pow_int is repeated squaring") {
  namespace m = apes::math;
  CHECK(m::pow_int(0.9, 0) == 1.0);
  CHECK(m::pow_int(0.9, 1) == 0.9);
  CHECK(m::pow_int(0.9, 2) == 0.9 * 0.9);
  CHECK(m::pow_int(2.0, 30) == 1073741824.0);
  CHECK(m::pow_int(0.999, 1000) == Approx(std::pow(0.999, 1000)).epsilon(1e-12));
}

TEST_CASE("the polar method's normals have mean 0 and variance 1, and resume with their spare") {
  apes::Rng rng(5);
  double s = 0, s2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = rng.normal();
    s += x;
    s2 += x * x;
  }
  CHECK(std::abs(s / n) < 0.01);
  CHECK(std::abs(s2 / n - 1) < 0.02);
  (void)rng.normal();  // leaves a spare
  apes::Rng copy = apes::Rng::from_state(rng.state());
  for (int i = 0; i < 5; ++i) CHECK(math_same_bits(rng.normal(), copy.normal()));
}
