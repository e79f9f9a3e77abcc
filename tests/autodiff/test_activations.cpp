// relu, tanh, sigmoid, softplus, clamp and their eval:: forms.
#include <catch2/catch.hpp>
#include <cmath>

#include "helpers.hpp"

using namespace adtest;
using namespace apes::ad;

namespace {
template <class F>
double check_unary(F f, M a, apes::Rng& rng) {
  const M w = random(rng, a.rows(), a.cols());
  return check([&](T& t, Leaves v) { return sum(f(v[0]) * t.constant(w)); }, {&a});
}
}  // namespace

TEST_CASE("relu, tanh, sigmoid and softplus have the right values") {
  apes::Rng rng(31);
  const M a = random(rng, 5, 7, -4, 4);
  T t;
  const V x = t.constant(a);
  CHECK(relu(x).value() == a.cwiseMax(0.0));
  CHECK(tanh(x).value().isApprox(M(a.array().tanh())));
  CHECK(sigmoid(x).value().isApprox(M(1.0 / (1.0 + (-a.array()).exp()))));
  CHECK(softplus(x).value().isApprox(M((1.0 + a.array().exp()).log())));
  CHECK(eval::softplus(a).isApprox(softplus(x).value()));
  CHECK(eval::sigmoid(a).isApprox(sigmoid(x).value()));
}

TEST_CASE("relu, tanh, sigmoid and softplus have the right gradients") {
  apes::Rng rng(32);
  CHECK(check_unary([](V x) { return relu(x); }, away_from_zero(rng, 6, 5), rng) < kTol);
  CHECK(check_unary([](V x) { return tanh(x); }, random(rng, 6, 5, -2, 2), rng) < kTol);
  CHECK(check_unary([](V x) { return sigmoid(x); }, random(rng, 6, 5, -4, 4), rng) < kTol);
  CHECK(check_unary([](V x) { return softplus(x); }, random(rng, 6, 5, -4, 4), rng) < kTol);
}

TEST_CASE("relu's vectorised backward matches its definition on a float matrix") {
  apes::Rng rng(33);
  apes::MatrixR a = random(rng, 37, 53).cast<float>(), g;
  apes::ad::Tape<float> t;
  const auto x = t.leaf(a, g);
  const auto w = t.constant(apes::MatrixR(random(rng, 37, 53).cast<float>()));
  t.backward(sum(relu(x) * w));
  const apes::MatrixR expect = (a.array() > 0.0f).select(w.value(), 0.0f);
  CHECK(g == expect);
}

TEST_CASE("softplus is finite and accurate for large magnitudes") {
  T t;
  M big(1, 4);
  big << -800.0, -40.0, 40.0, 800.0;
  M g;
  const V x = t.leaf(big, g);
  const V y = softplus(x);
  CHECK(y.value().allFinite());
  CHECK(y.value()(0, 3) == Approx(800.0));
  CHECK(y.value()(0, 1) == Approx(std::exp(-40.0)).epsilon(1e-12));
  t.backward(sum(y));
  CHECK(g(0, 0) == Approx(0.0).margin(1e-300));
  CHECK(g(0, 1) == Approx(std::exp(-40.0)).epsilon(1e-10));  // sigmoid(-40)
  CHECK(g(0, 3) == Approx(1.0));
}

TEST_CASE("clamp has gradient one inside and at the bounds, zero outside") {
  apes::Rng rng(34);
  CHECK(check_unary([](V x) { return clamp(x, -0.5, 0.4); }, away_from_zero(rng, 6, 6, 0.05, 1),
                    rng) < kTol);
  M a(1, 5), g;
  a << -2.0, -0.5, 0.0, 0.4, 3.0;
  T t;
  const V y = clamp(t.leaf(a, g), -0.5, 0.4);
  M expect_value(1, 5), expect_grad(1, 5);
  expect_value << -0.5, -0.5, 0.0, 0.4, 0.4;
  expect_grad << 0.0, 1.0, 1.0, 1.0, 0.0;
  CHECK(y.value() == expect_value);
  t.backward(sum(y));
  CHECK(g == expect_grad);
  CHECK_THROWS_WITH(clamp(t.constant(a), 1.0, -1.0), Catch::Contains("clamp"));
}
