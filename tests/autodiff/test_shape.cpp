// concat_cols, slice_cols, gather_rows, select.
#include <catch2/catch.hpp>
#include <vector>

#include "helpers.hpp"

using namespace adtest;
using namespace apes::ad;

TEST_CASE("concat_cols and slice_cols have the right values and gradients") {
  apes::Rng rng(61);
  M a = random(rng, 3, 2), b = random(rng, 3, 4), c = random(rng, 3, 1);
  T t;
  const V cat = concat_cols({t.constant(a), t.constant(b), t.constant(c)});
  REQUIRE(cat.cols() == 7);
  CHECK(cat.value().leftCols(2) == a);
  CHECK(cat.value().middleCols(2, 4) == b);
  CHECK(cat.value().rightCols(1) == c);
  CHECK(slice_cols(cat, 2, 4).value() == b);
  const M w = random(rng, 3, 7), ws = random(rng, 3, 3);
  CHECK(check(
            [&](T& tt, Leaves v) {
              return sum(concat_cols({v[0], v[1], v[2]}) * tt.constant(w));
            },
            {&a, &b, &c}) < kTol);
  CHECK(check([&](T& tt, Leaves v) { return sum(slice_cols(v[0], 1, 3) * tt.constant(ws)); },
              {&b}) < kTol);
  // Runtime-length operand lists and an operand repeated.
  const M w5 = random(rng, 3, 5);
  CHECK(check(
            [&](T& tt, Leaves v) {
              std::vector<V> parts{v[0], v[0], v[1]};
              return sum(square(concat_cols(parts)) * tt.constant(w5));
            },
            {&a, &c}) < kTol);
}

TEST_CASE("concat_cols and slice_cols reject bad shapes naming the op") {
  T t;
  const V a = t.constant(M::Ones(3, 2)), b = t.constant(M::Ones(4, 2));
  CHECK_THROWS_WITH(concat_cols({a, b}), Catch::Contains("concat_cols") && Catch::Contains("3x2") &&
                                             Catch::Contains("4x2"));
  CHECK_THROWS_WITH(slice_cols(a, 1, 2), Catch::Contains("slice_cols") && Catch::Contains("3x2"));
}

TEST_CASE("gather_rows picks one entry per row and scatters its gradient back") {
  apes::Rng rng(62);
  M a = random(rng, 4, 3);
  const std::vector<Index> idx{2, 0, 1, 2};
  T t;
  const V g = gather_rows(t.constant(a), idx);
  REQUIRE(g.rows() == 4);
  REQUIRE(g.cols() == 1);
  for (Index i = 0; i < 4; ++i) CHECK(g.value()(i, 0) == a(i, idx[std::size_t(i)]));
  const M w = random(rng, 4, 1);
  CHECK(check([&](T& tt, Leaves v) { return sum(gather_rows(v[0], idx) * tt.constant(w)); }, {&a}) <
        kTol);
  CHECK_THROWS_WITH(gather_rows(t.constant(a), std::vector<Index>{0, 1}),
                    Catch::Contains("gather_rows") && Catch::Contains("4x3"));
  CHECK_THROWS_WITH(gather_rows(t.constant(a), std::vector<Index>{0, 1, 3, 0}),
                    Catch::Contains("index 3"));
}

TEST_CASE("select routes each entry's gradient to the chosen operand") {
  apes::Rng rng(63);
  M a = random(rng, 3, 4), b = random(rng, 3, 4);
  M cond = M::Zero(3, 4);
  cond(0, 1) = 1;
  cond(2, 3) = -2;  // any nonzero chooses a
  cond(1, 0) = 1;
  T t;
  const V s = select(cond, t.constant(a), t.constant(b));
  for (Index i = 0; i < 3; ++i)
    for (Index j = 0; j < 4; ++j) CHECK(s.value()(i, j) == (cond(i, j) != 0 ? a(i, j) : b(i, j)));
  const M w = random(rng, 3, 4);
  CHECK(check([&](T& tt, Leaves v) { return sum(select(cond, v[0], v[1]) * tt.constant(w)); },
              {&a, &b}) < kTol);
  CHECK_THROWS_WITH(select(M::Ones(2, 4), t.constant(a), t.constant(b)),
                    Catch::Contains("select") && Catch::Contains("2x4") && Catch::Contains("3x4"));
}
