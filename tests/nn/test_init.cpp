#include <catch2/catch.hpp>
#include <cmath>

#include "apes/nn.hpp"

using apes::Matrix;
using apes::Rng;

namespace {
double max_abs(const Matrix<double>& m) { return m.cwiseAbs().maxCoeff(); }
double variance(const Matrix<double>& m) {
  const double mu = m.mean();
  return (m.array() - mu).square().mean();
}
}  // namespace

TEST_CASE("Glorot uniform draws inside its bound with the uniform variance") {
  Rng rng(1);
  Matrix<double> w(200, 300);
  apes::nn::glorot_uniform(w, rng);
  const double bound = std::sqrt(6.0 / 500.0);
  CHECK(max_abs(w) <= bound);
  CHECK(max_abs(w) > 0.99 * bound);
  CHECK(variance(w) == Approx(bound * bound / 3).epsilon(0.02));
  CHECK(std::abs(w.mean()) < 0.01 * bound);
}

TEST_CASE("He uniform uses the fan-in bound sqrt of 6 over fan_in") {
  Rng rng(2);
  Matrix<double> w(150, 400);
  apes::nn::he_uniform(w, rng);
  const double bound = std::sqrt(6.0 / 150.0);
  CHECK(max_abs(w) <= bound);
  CHECK(variance(w) == Approx(2.0 / 150.0).epsilon(0.02));  // He: Var = 2 / fan_in
}

TEST_CASE("the PyTorch default Linear init bounds weight and bias by one over sqrt fan_in") {
  Rng rng(3);
  Matrix<double> w(64, 500), b(1, 500);
  apes::nn::torch_linear_init(w, b, rng);
  CHECK(max_abs(w) <= 0.125);
  CHECK(max_abs(b) <= 0.125);
  CHECK(max_abs(b) > 0.1);
  CHECK(variance(w) == Approx(0.125 * 0.125 / 3).epsilon(0.03));
}

TEST_CASE("initialisation is fixed by the seed and differs between seeds") {
  Rng a(7), b(7), c(8);
  apes::nn::Linear<float> la(5, 4, a), lb(5, 4, b), lc(5, 4, c);
  CHECK(la.weight.value == lb.weight.value);
  CHECK(la.weight.value != lc.weight.value);
  CHECK(la.bias.value.isZero());  // Glorot default: zero bias
  CHECK(la.weight.grad.isZero());
  CHECK(la.weight.name == "linear.weight");
  Rng z(1);
  apes::nn::Linear<float> lz(3, 2, z, apes::nn::Init::Zeros);
  CHECK(lz.weight.value.isZero());
}
