// Broadcasting arithmetic, scalar arithmetic, elementwise math, minimum / maximum.
#include <catch2/catch.hpp>

#include "helpers.hpp"

using namespace adtest;
using namespace apes::ad;

namespace {

// Every broadcast mode: b (or a) the same shape, a 1 x m row, an n x 1 column, 1 x 1.
struct Mode {
  const char* name;
  Index ar, ac, br, bc;
};
constexpr Mode kModes[] = {
    {"same shape", 4, 3, 4, 3}, {"b is a row", 4, 3, 1, 3},  {"b is a column", 4, 3, 4, 1},
    {"b is 1x1", 4, 3, 1, 1},   {"a is a row", 1, 3, 4, 3},  {"a is a column", 4, 1, 4, 3},
    {"a is 1x1", 1, 1, 4, 3},   {"row vectors", 1, 5, 1, 5}, {"column and 1x1", 6, 1, 1, 1},
};

// A non-uniform weighting makes every output entry matter to the loss.
template <class Op>
void check_binary(Op op, double lo, double hi) {
  apes::Rng rng(21);
  for (const Mode& m : kModes) {
    M a = random(rng, m.ar, m.ac, lo, hi), b = random(rng, m.br, m.bc, lo, hi);
    const M w = random(rng, std::max(m.ar, m.br), std::max(m.ac, m.bc));
    INFO("mode: " << m.name);
    T probe;
    const V r = op(probe.constant(a), probe.constant(b));
    CHECK(r.rows() == w.rows());
    CHECK(r.cols() == w.cols());
    CHECK(check([&](T& t, Leaves v) { return sum(op(v[0], v[1]) * t.constant(w)); }, {&a, &b}) <
          kTol);
  }
}

}  // namespace

TEST_CASE("a + b has the right gradients in every broadcast mode") {
  check_binary([](V a, V b) { return a + b; }, -1, 1);
}
TEST_CASE("a - b has the right gradients in every broadcast mode") {
  check_binary([](V a, V b) { return a - b; }, -1, 1);
}
TEST_CASE("a * b has the right gradients in every broadcast mode") {
  check_binary([](V a, V b) { return a * b; }, -1, 1);
}
TEST_CASE("a / b has the right gradients in every broadcast mode") {
  check_binary([](V a, V b) { return a / b; }, 0.5, 2);
}

TEST_CASE("broadcast forward values equal Eigen's rowwise and colwise broadcasts") {
  apes::Rng rng(22);
  const M a = random(rng, 5, 4), row = random(rng, 1, 4), col = random(rng, 5, 1);
  T t;
  const V va = t.constant(a), vr = t.constant(row), vc = t.constant(col);
  CHECK((va + vr).value().isApprox(M(a.rowwise() + row.row(0))));
  CHECK((vr - va).value().isApprox(M((-a).rowwise() + row.row(0))));
  CHECK((va * vc).value().isApprox(M(a.array().colwise() * col.col(0).array())));
  CHECK((vc / va).value().isApprox(M(a.array().inverse().colwise() * col.col(0).array())));
}

TEST_CASE("shapes that do not broadcast throw naming the op and both shapes") {
  T t;
  const V a = t.constant(M::Ones(4, 3)), b = t.constant(M::Ones(2, 3));
  const V row = t.constant(M::Ones(1, 3)), col = t.constant(M::Ones(4, 1));
  CHECK_THROWS_AS(a + b, apes::Error);
  CHECK_THROWS_WITH(a + b,
                    Catch::Contains("add") && Catch::Contains("4x3") && Catch::Contains("2x3"));
  CHECK_THROWS_WITH(a - b, Catch::Contains("sub"));
  CHECK_THROWS_WITH(a * b, Catch::Contains("mul"));
  CHECK_THROWS_WITH(b / a, Catch::Contains("div") && Catch::Contains("2x3"));
  // An outer broadcast (row against column) is not supported either.
  CHECK_THROWS_WITH(row * col, Catch::Contains("1x3") && Catch::Contains("4x1"));
}

TEST_CASE("scalar arithmetic has the right values and gradients") {
  apes::Rng rng(23);
  M a = random(rng, 3, 4, 0.5, 2);
  const M w = random(rng, 3, 4);
  T probe;
  const V pa = probe.constant(a);
  CHECK((pa + 2.0).value().isApprox(M(a.array() + 2.0)));
  CHECK((2.0 - pa).value().isApprox(M(2.0 - a.array())));
  CHECK((3.0 / pa).value().isApprox(M(3.0 / a.array())));
  CHECK((-pa).value().isApprox(M(-a)));
  auto loss = [&](auto f) {
    return check([&](T& t, Leaves v) { return sum(f(v[0]) * t.constant(w)); }, {&a});
  };
  CHECK(loss([](V x) { return x + 2.0; }) < kTol);
  CHECK(loss([](V x) { return 2.0 + x; }) < kTol);
  CHECK(loss([](V x) { return x - 1.5; }) < kTol);
  CHECK(loss([](V x) { return 1.5 - x; }) < kTol);
  CHECK(loss([](V x) { return x * 3.0; }) < kTol);
  CHECK(loss([](V x) { return -0.5 * x; }) < kTol);
  CHECK(loss([](V x) { return x / 4.0; }) < kTol);
  CHECK(loss([](V x) { return 3.0 / x; }) < kTol);
  CHECK(loss([](V x) { return -x; }) < kTol);
}

TEST_CASE("exp, log, square and sqrt have the right values and gradients") {
  apes::Rng rng(24);
  M a = random(rng, 3, 5, 0.3, 2);
  const M w = random(rng, 3, 5);
  T probe;
  const V pa = probe.constant(a);
  CHECK(exp(pa).value().isApprox(M(a.array().exp())));
  CHECK(log(pa).value().isApprox(M(a.array().log())));
  CHECK(square(pa).value().isApprox(M(a.array().square())));
  CHECK(sqrt(pa).value().isApprox(M(a.array().sqrt())));
  auto loss = [&](auto f) {
    return check([&](T& t, Leaves v) { return sum(f(v[0]) * t.constant(w)); }, {&a});
  };
  CHECK(loss([](V x) { return exp(x); }) < kTol);
  CHECK(loss([](V x) { return log(x); }) < kTol);
  CHECK(loss([](V x) { return square(x); }) < kTol);
  CHECK(loss([](V x) { return sqrt(x); }) < kTol);
}

TEST_CASE("minimum and maximum pass the gradient to the chosen operand") {
  apes::Rng rng(25);
  M a = random(rng, 4, 4), b = random(rng, 4, 4);
  // Keep the operands apart so the finite difference never crosses a tie.
  for (Index i = 0; i < 4; ++i)
    for (Index j = 0; j < 4; ++j)
      if (std::abs(a(i, j) - b(i, j)) < 0.05) b(i, j) += 0.2;
  const M w = random(rng, 4, 4);
  T probe;
  CHECK(minimum(probe.constant(a), probe.constant(b)).value() == a.cwiseMin(b));
  CHECK(maximum(probe.constant(a), probe.constant(b)).value() == a.cwiseMax(b));
  CHECK(check([&](T& t, Leaves v) { return sum(minimum(v[0], v[1]) * t.constant(w)); }, {&a, &b}) <
        kTol);
  CHECK(check([&](T& t, Leaves v) { return sum(maximum(v[0], v[1]) * t.constant(w)); }, {&a, &b}) <
        kTol);
  // Ties send the whole gradient to a.
  M x = M::Ones(1, 2), gx, y = M::Ones(1, 2), gy;
  T t;
  t.backward(sum(minimum(t.leaf(x, gx), t.leaf(y, gy))));
  CHECK(gx == M::Ones(1, 2));
  CHECK(gy.isZero(0));
  T t2;
  CHECK_THROWS_WITH(minimum(t2.constant(M::Ones(2, 2)), t2.constant(M::Ones(1, 2))),
                    Catch::Contains("minimum") && Catch::Contains("2x2") && Catch::Contains("1x2"));
}

TEST_CASE("an operand used on both sides of a broadcast op gets both contributions") {
  apes::Rng rng(26);
  M a = random(rng, 3, 3, 0.5, 1.5);
  CHECK(check([&](T&, Leaves v) { return sum(v[0] * v[0] + v[0] / v[0]); }, {&a}) < kTol);
}
