// softmax_rows, log_softmax_rows, logsumexp_rows and their eval:: forms.
#include <catch2/catch.hpp>
#include <cmath>

#include "helpers.hpp"

using namespace adtest;
using namespace apes::ad;

TEST_CASE("row-wise softmax, log-softmax and logsumexp have the right values") {
  apes::Rng rng(41);
  const M a = random(rng, 4, 6, -3, 3);
  T t;
  const V x = t.constant(a);
  const M sm = softmax_rows(x).value(), lsm = log_softmax_rows(x).value();
  const M lse = logsumexp_rows(x).value();
  REQUIRE(lse.rows() == 4);
  REQUIRE(lse.cols() == 1);
  for (Index i = 0; i < 4; ++i) {
    const double z = a.row(i).array().exp().sum();
    CHECK(lse(i, 0) == Approx(std::log(z)));
    CHECK(sm.row(i).sum() == Approx(1.0));
    for (Index j = 0; j < 6; ++j) {
      CHECK(sm(i, j) == Approx(std::exp(a(i, j)) / z));
      CHECK(lsm(i, j) == Approx(a(i, j) - std::log(z)));
    }
  }
  CHECK(eval::softmax_rows(a) == sm);
  CHECK(eval::log_softmax_rows(a) == lsm);
  CHECK(eval::logsumexp_rows(a) == lse);
}

TEST_CASE("softmax family is stable for large logits") {
  M a(2, 3);
  a << 1000.0, 1001.0, 999.0, -1000.0, -1000.0, -1000.0;
  const M sm = eval::softmax_rows(a), lsm = eval::log_softmax_rows(a);
  CHECK(sm.allFinite());
  CHECK(lsm.allFinite());
  CHECK(sm(1, 0) == Approx(1.0 / 3));
  CHECK(eval::logsumexp_rows(a)(0, 0) ==
        Approx(1001.0 + std::log(1.0 + std::exp(-1.0) + std::exp(-2.0))));
  CHECK(eval::logsumexp_rows(a)(1, 0) == Approx(-1000.0 + std::log(3.0)));
}

TEST_CASE("softmax family gradients match finite differences") {
  apes::Rng rng(42);
  M a = random(rng, 5, 4, -2, 2);
  const M w = random(rng, 5, 4), wc = random(rng, 5, 1);
  CHECK(check([&](T& t, Leaves v) { return sum(softmax_rows(v[0]) * t.constant(w)); }, {&a}) <
        kTol);
  CHECK(check([&](T& t, Leaves v) { return sum(log_softmax_rows(v[0]) * t.constant(w)); }, {&a}) <
        kTol);
  CHECK(check([&](T& t, Leaves v) { return sum(logsumexp_rows(v[0]) * t.constant(wc)); }, {&a}) <
        kTol);
  // A single row, as for one attention mask.
  M m = random(rng, 1, 7, -1, 1);
  const M w1 = random(rng, 1, 7);
  CHECK(check([&](T& t, Leaves v) { return sum(softmax_rows(v[0]) * t.constant(w1)); }, {&m}) <
        kTol);
}

TEST_CASE("softmax of an empty row is rejected") {
  T t;
  CHECK_THROWS_WITH(softmax_rows(t.constant(M(3, 0))),
                    Catch::Contains("softmax_rows") && Catch::Contains("3x0"));
}
