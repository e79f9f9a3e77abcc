// The tape itself: leaves, accumulation, detach, clear() and the arena, errors.
#include <catch2/catch.hpp>

#include "helpers.hpp"

using namespace adtest;
using namespace apes::ad;

TEST_CASE("a leaf references its value and backward adds into its gradient") {
  apes::Rng rng(1);
  M w = random(rng, 3, 2), g;
  T t;
  const V x = t.leaf(w, g);
  CHECK(&x.value() == &w);
  REQUIRE(g.rows() == 3);
  REQUIRE(g.cols() == 2);
  CHECK(g.isZero(0));
  t.backward(sum(x * x));
  CHECK(g.isApprox(2 * w));
  CHECK(&x.grad() == &g);
}

TEST_CASE("leaves accumulate gradients across two backward calls until the owner zeroes them") {
  apes::Rng rng(2);
  M w = random(rng, 4, 3), g;
  const M x0 = random(rng, 5, 4);
  T t;
  auto step = [&] {
    t.clear();
    const V x = t.constant(x0);
    t.backward(sum(matmul(x, t.leaf(w, g))));
  };
  step();
  const M once = g;
  // d sum(x w) / d w = x^T 1.
  CHECK(once.isApprox(x0.transpose() * M::Ones(5, 3)));
  step();
  CHECK(g.isApprox(2 * once));
  // Backward twice on the same recording accumulates as well.
  g.setZero();
  const V x = t.constant(x0);
  const V loss = sum(matmul(x, t.leaf(w, g)));
  t.backward(loss);
  t.backward(loss);
  CHECK(g.isApprox(2 * once));
}

TEST_CASE("a parameter used twice receives the sum of both contributions") {
  apes::Rng rng(3);
  M w = random(rng, 2, 2), g;
  T t;
  const V a = t.leaf(w, g);
  const V b = t.leaf(w, g);  // the same parameter bound twice
  t.backward(sum(a) + sum(b * 3.0));
  CHECK(g.isApprox(M::Constant(2, 2, 4.0)));
}

TEST_CASE("detach stops gradients but keeps the value") {
  apes::Rng rng(4);
  M w = random(rng, 3, 3), g;
  T t;
  const V x = t.leaf(w, g);
  const V d = detach(x);
  CHECK(d.value() == w);
  // loss = sum(x * detach(x)): gradient is detach(x) = w, not 2w.
  t.backward(sum(x * d));
  CHECK(g.isApprox(w));
  g.setZero();
  t.backward(sum(square(detach(x))));
  CHECK(g.isZero(0));
}

TEST_CASE("constants receive no gradient and unreached nodes read as zero gradients") {
  T t;
  M w = M::Constant(2, 2, 1.5), g;
  const V c = t.constant(M::Constant(2, 2, 2.0));
  const V x = t.leaf(w, g);
  const V unused = exp(x);
  const V loss = sum(c * x);
  t.backward(loss);
  CHECK(g.isApprox(M::Constant(2, 2, 2.0)));
  CHECK(unused.grad().isZero(0));
  CHECK(unused.grad().rows() == 2);
  CHECK(loss.grad()(0, 0) == 1.0);
  CHECK(c.grad().isZero(0));
}

TEST_CASE("an intermediate node's gradient is available after backward") {
  T t;
  M w = M::Constant(1, 3, 2.0), g;
  const V x = t.leaf(w, g);
  const V y = x * 3.0;
  t.backward(sum(square(y)));
  CHECK(y.grad().isApprox(2 * y.value()));  // d sum(y^2) / dy = 2y
  CHECK(g.isApprox(M::Constant(1, 3, 36.0)));
}

TEST_CASE("clear keeps every node's memory and re-recording the same graph reuses it") {
  apes::Rng rng(5);
  M w = random(rng, 6, 5), g;
  const M x0 = random(rng, 7, 6);
  T t;
  std::vector<const double*> values, grads;
  auto record = [&] {
    t.clear();
    const V x = t.constant(x0);
    const V h = tanh(matmul(x, t.leaf(w, g)));
    const V loss = mean(square(h));
    t.backward(loss);
    return std::vector<V>{x, h, loss};
  };
  const auto first = record();
  const std::size_t n = t.size(), cap = t.capacity();
  for (const V& v : first) {
    values.push_back(v.value().data());
    grads.push_back(v.grad().data());
  }
  for (int it = 0; it < 3; ++it) {
    const auto again = record();
    CHECK(t.size() == n);
    CHECK(t.capacity() == cap);
    for (std::size_t i = 0; i < again.size(); ++i) {
      CHECK(again[i].index() == first[i].index());
      CHECK(again[i].value().data() == values[i]);
      CHECK(again[i].grad().data() == grads[i]);
    }
  }
  t.clear();
  CHECK(t.size() == 0);
  CHECK(t.capacity() == cap);
}

TEST_CASE("the arena grows past one chunk of nodes and keeps node addresses stable") {
  T t;
  M w = M::Constant(1, 1, 0.5), g;
  V x = t.leaf(w, g);
  const M* first_value = &x.value();
  for (int i = 0; i < 600; ++i) x = x * 1.001 + 0.0;
  CHECK(t.size() == 1201);
  CHECK(&t.node(0).val() == first_value);
  t.backward(x);
  CHECK(g(0, 0) == Approx(std::pow(1.001, 600)));
}

TEST_CASE("backward rejects a loss that is not 1x1 or belongs to another tape") {
  T t, other;
  M w = M::Ones(2, 2), g;
  const V x = t.leaf(w, g);
  CHECK_THROWS_AS(t.backward(x), apes::Error);
  CHECK_THROWS_WITH(t.backward(x), Catch::Contains("1x1") && Catch::Contains("2x2"));
  const V y = other.constant(M::Ones(1, 1));
  CHECK_THROWS_WITH(t.backward(y), Catch::Contains("tape"));
  CHECK_THROWS_WITH(x + y, Catch::Contains("different tapes"));
  CHECK_THROWS_WITH(V() + x, Catch::Contains("empty"));
}

TEST_CASE("a leaf whose gradient matrix has another shape is rejected") {
  T t;
  M w = M::Ones(2, 3), g = M::Zero(3, 2);
  CHECK_THROWS_WITH(t.leaf(w, g),
                    Catch::Contains("leaf") && Catch::Contains("3x2") && Catch::Contains("2x3"));
}

TEST_CASE("an operand recorded before clear is rejected") {
  T t;
  const V a = t.constant(M::Ones(2, 2));
  const V b = t.constant(M::Ones(2, 2));
  t.clear();
  const V c = t.constant(M::Ones(2, 2));
  CHECK_NOTHROW(c + c);
  CHECK_THROWS_WITH(c + b, Catch::Contains("cleared"));
  (void)a;
}

TEST_CASE("constants can be recorded from Eigen expressions and the tape works in float") {
  apes::ad::Tape<float> t;
  apes::MatrixR w = apes::MatrixR::Constant(2, 3, 0.5f), g;
  const auto c = t.constant(apes::MatrixR::Ones(2, 3) * 2.0f);
  const auto x = t.leaf(w, g);
  const auto loss = sum(c * x) + 1.0f;
  CHECK(loss.value()(0, 0) == Approx(7.0f));
  t.backward(loss);
  CHECK(g.isApprox(apes::MatrixR::Constant(2, 3, 2.0f)));
}
