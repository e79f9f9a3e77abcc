#include <array>
#include <catch2/catch.hpp>
#include <cmath>

#include "apes/core.hpp"

namespace {
constexpr double constexpr_uniform_mean() {
  apes::Rng rng(7);
  double s = 0;
  for (int i = 0; i < 1000; ++i) s += rng.uniform();
  return s / 1000;
}
constexpr std::size_t constexpr_categorical() {
  apes::Rng rng(3);
  std::array<double, 3> w{0.0, 1.0, 0.0};
  return rng.categorical(std::span<const double>(w));
}
}  // namespace

static_assert(constexpr_uniform_mean() > 0.45 && constexpr_uniform_mean() < 0.55,
              "Rng::uniform must be usable in constant expressions");
static_assert(constexpr_categorical() == 1, "categorical with one positive weight picks it");

TEST_CASE("the same seed gives the same sequence, different seeds differ") {
  apes::Rng a(42), b(42), c(43);
  bool all_equal_ab = true, all_equal_ac = true;
  for (int i = 0; i < 100; ++i) {
    const auto x = a.next(), y = b.next(), z = c.next();
    all_equal_ab = all_equal_ab && x == y;
    all_equal_ac = all_equal_ac && x == z;
  }
  CHECK(all_equal_ab);
  CHECK_FALSE(all_equal_ac);
}

TEST_CASE("streams of one seed are distinct and reproducible") {
  apes::Rng s0(5, 0), s1(5, 1), s1b(5, 1);
  CHECK(s0.next() != s1.next());
  apes::Rng t1(5, 1);
  CHECK(t1.next() == s1b.next());
}

TEST_CASE("split gives a child unlike its parent and is reproducible") {
  apes::Rng p(9), q(9);
  apes::Rng child = p.split();
  apes::Rng child2 = q.split();
  CHECK(child == child2);
  CHECK(child.next() != p.next());
}

TEST_CASE("uniform lies in the half-open unit interval and has the right moments") {
  apes::Rng rng(1);
  const int n = 200000;
  double s = 0, s2 = 0, lo = 1, hi = 0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform();
    s += u;
    s2 += u * u;
    lo = std::min(lo, u);
    hi = std::max(hi, u);
  }
  CHECK(lo >= 0.0);
  CHECK(hi < 1.0);
  CHECK(s / n == Approx(0.5).margin(0.005));
  CHECK(s2 / n - (s / n) * (s / n) == Approx(1.0 / 12).margin(0.002));
}

TEST_CASE("below(n) is uniform over 0 to n-1") {
  apes::Rng rng(2);
  std::array<int, 7> counts{};
  const int n = 70000;
  for (int i = 0; i < n; ++i) ++counts[rng.below(7)];
  for (int c : counts) CHECK(c == Approx(n / 7.0).epsilon(0.05));
  CHECK_THROWS_AS(rng.below(0), apes::Error);
}

TEST_CASE("normal has mean 0 and variance 1") {
  apes::Rng rng(3);
  const int n = 200000;
  double s = 0, s2 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = rng.normal();
    s += x;
    s2 += x * x;
  }
  CHECK(s / n == Approx(0.0).margin(0.01));
  CHECK(s2 / n == Approx(1.0).margin(0.02));
}

TEST_CASE("categorical follows its weights and rejects an all-zero weight vector") {
  apes::Rng rng(4);
  std::array<double, 3> w{1.0, 2.0, 7.0};
  std::array<int, 3> counts{};
  const int n = 100000;
  for (int i = 0; i < n; ++i) ++counts[rng.categorical(std::span<const double>(w))];
  CHECK(counts[0] / double(n) == Approx(0.1).margin(0.01));
  CHECK(counts[1] / double(n) == Approx(0.2).margin(0.01));
  CHECK(counts[2] / double(n) == Approx(0.7).margin(0.01));
  std::array<double, 2> zero{0.0, 0.0};
  CHECK_THROWS_AS(rng.categorical(std::span<const double>(zero)), apes::Error);
}

TEST_CASE("an Error names the problem and the place") {
  try {
    throw apes::Error("batch must be positive", "config key 'stage1.batch'");
  } catch (const apes::Error& e) {
    CHECK(std::string(e.what()) == "batch must be positive (in config key 'stage1.batch')");
    CHECK(e.problem() == "batch must be positive");
  }
  try {
    apes::check(false, "bad size");
    FAIL("check(false) must throw");
  } catch (const apes::Error& e) {
    CHECK(std::string(e.what()).find("test_rng.cpp:") != std::string::npos);
  }
}
