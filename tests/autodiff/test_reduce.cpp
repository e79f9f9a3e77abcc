// sum, mean, row_sum, row_mean, col_sum, col_mean, masked_mean.
#include <catch2/catch.hpp>

#include "helpers.hpp"

using namespace adtest;
using namespace apes::ad;

TEST_CASE("reductions have the right values and shapes") {
  apes::Rng rng(51);
  const M a = random(rng, 4, 5);
  T t;
  const V x = t.constant(a);
  CHECK(sum(x).value()(0, 0) == Approx(a.sum()));
  CHECK(mean(x).value()(0, 0) == Approx(a.mean()));
  CHECK(row_sum(x).value().isApprox(M(a.rowwise().sum())));
  CHECK(row_mean(x).value().isApprox(M(a.rowwise().mean())));
  CHECK(col_sum(x).value().isApprox(M(a.colwise().sum())));
  CHECK(col_mean(x).value().isApprox(M(a.colwise().mean())));
  CHECK(row_sum(x).rows() == 4);
  CHECK(row_sum(x).cols() == 1);
  CHECK(col_mean(x).rows() == 1);
  CHECK(col_mean(x).cols() == 5);
}

TEST_CASE("reduction gradients match finite differences") {
  apes::Rng rng(52);
  M a = random(rng, 4, 5);
  const M wr = random(rng, 4, 1), wc = random(rng, 1, 5);
  CHECK(check([&](T&, Leaves v) { return sum(v[0]) * 1.5; }, {&a}) < kTol);
  CHECK(check([&](T&, Leaves v) { return square(mean(v[0])); }, {&a}) < kTol);
  CHECK(check([&](T& t, Leaves v) { return sum(row_sum(v[0]) * t.constant(wr)); }, {&a}) < kTol);
  CHECK(check([&](T& t, Leaves v) { return sum(row_mean(v[0]) * t.constant(wr)); }, {&a}) < kTol);
  CHECK(check([&](T& t, Leaves v) { return sum(col_sum(v[0]) * t.constant(wc)); }, {&a}) < kTol);
  CHECK(check([&](T& t, Leaves v) { return sum(col_mean(v[0]) * t.constant(wc)); }, {&a}) < kTol);
}

TEST_CASE("masked_mean averages only the kept entries and differentiates through them") {
  apes::Rng rng(53);
  M a = random(rng, 6, 2);
  M mask = M::Ones(6, 2);
  mask.bottomRows(2).setZero();  // two padded steps
  T t;
  const V mm = masked_mean(t.constant(a), mask);
  CHECK(mm.value()(0, 0) == Approx(a.topRows(4).mean()));
  CHECK(check([&](T&, Leaves v) { return square(masked_mean(v[0], mask)); }, {&a}) < kTol);
  M g, b = a;
  T t2;
  t2.backward(masked_mean(t2.leaf(b, g), mask));
  CHECK(g.bottomRows(2).isZero(0));
  CHECK(g.topRows(4).isApprox(M::Constant(4, 2, 1.0 / 8)));
  CHECK_THROWS_WITH(masked_mean(t.constant(a), M::Zero(6, 2)), Catch::Contains("masked_mean"));
  CHECK_THROWS_WITH(masked_mean(t.constant(a), M::Ones(6, 1)), Catch::Contains("masked_mean") &&
                                                                   Catch::Contains("6x2") &&
                                                                   Catch::Contains("6x1"));
}
