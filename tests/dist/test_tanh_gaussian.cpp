#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>
#include <span>
#include <vector>

#include "apes/dist.hpp"
#include "randn.hpp"

using apes::Index;
using apes::Matrix;
using apes::Rng;
using apes::Tanh;
namespace ad = apes::ad;

namespace {
using apes::test::randn;
Matrix<double> scalar(double x) { return Matrix<double>::Constant(1, 1, x); }
// The textbook density of a = tanh(u): N(u; mu, sigma) / (1 - tanh(u)^2), one dimension.
double naive_log_prob(double mu, double log_std, double u) {
  const double s = std::exp(log_std);
  const double z = (u - mu) / s;
  return -0.5 * z * z - log_std - 0.5 * std::log(2 * std::numbers::pi) -
         std::log(1 - std::tanh(u) * std::tanh(u));
}
}  // namespace

TEST_CASE("the one-dimensional tanh-Gaussian density integrates to one over the action range") {
  const Tanh dist;
  for (auto [mu, log_std] : std::vector<std::pair<double, double>>{
           {0.0, 0.0}, {0.3, std::log(0.5)}, {-1.0, std::log(0.2)}, {1.5, std::log(0.8)}}) {
    // Midpoint rule over a in (-1, 1), evaluating the density at u = atanh(a).
    const int n = 200000;
    double total = 0;
    for (int i = 0; i < n; ++i) {
      const double a = -1.0 + (i + 0.5) * (2.0 / n);
      const double lp = dist.log_prob(scalar(mu), scalar(log_std), scalar(std::atanh(a)))(0, 0);
      total += std::exp(lp) * (2.0 / n);
    }
    INFO("mu " << mu << " log_std " << log_std);
    CHECK(total == Approx(1.0).margin(2e-4));
  }
}

TEST_CASE("the stable tanh correction matches the textbook form and stays finite for large u") {
  const Tanh dist;
  for (double u : {-3.0, -0.5, 0.0, 0.2, 1.7, 4.0}) {
    const double lp = dist.log_prob(scalar(0.1), scalar(-0.3), scalar(u))(0, 0);
    CHECK(lp == Approx(naive_log_prob(0.1, -0.3, u)).epsilon(1e-9));
    CHECK(Tanh::correction(scalar(u))(0, 0) ==
          Approx(std::log(1 - std::tanh(u) * std::tanh(u))).epsilon(1e-9));
  }
  // At u = 30, 1 - tanh(u)^2 rounds to 0 in double; the stable form gives 2 (log 2 - u).
  const double c = Tanh::correction(scalar(30.0))(0, 0);
  CHECK(std::isfinite(c));
  CHECK(c == Approx(2 * (std::log(2.0) - 30.0)).epsilon(1e-12));
  const Matrix<float> uf = Matrix<float>::Constant(1, 1, -30.0f);
  CHECK(std::isfinite(Tanh::correction(uf)(0, 0)));
  // The density of several dimensions is the sum over dimensions.
  Matrix<double> mu(1, 2), ls(1, 2), u(1, 2);
  mu << 0.1, -0.4;
  ls << -0.3, 0.2;
  u << 0.5, -1.2;
  CHECK(dist.log_prob(mu, ls, u)(0, 0) ==
        Approx(naive_log_prob(0.1, -0.3, 0.5) + naive_log_prob(-0.4, 0.2, -1.2)).epsilon(1e-9));
}

TEST_CASE("the tanh-Gaussian log-std is clipped with a configurable cap") {
  const Tanh dist;  // [-20, 2]
  const Tanh capped{.log_std_max = -3};
  CHECK(dist.log_prob(scalar(0), scalar(5.0), scalar(0.3))(0, 0) ==
        Approx(dist.log_prob(scalar(0), scalar(2.0), scalar(0.3))(0, 0)));
  CHECK(dist.log_prob(scalar(0), scalar(-25.0), scalar(0))(0, 0) ==
        Approx(dist.log_prob(scalar(0), scalar(-20.0), scalar(0))(0, 0)));
  CHECK(capped.log_prob(scalar(0), scalar(-1.0), scalar(0.01))(0, 0) ==
        Approx(naive_log_prob(0, -3.0, 0.01)).epsilon(1e-9));
  CHECK(capped.clip_log_std(-1.0) == -3.0);
  CHECK_THROWS_AS((Tanh{.log_std_min = 1, .log_std_max = 0}.validate()), apes::Error);
  // On the tape the clipped log-std gets no gradient.
  ad::Tape<double> tape;
  Matrix<double> ls = scalar(-1.0), g = Matrix<double>::Zero(1, 1);
  const auto lp = capped.log_prob(tape.constant(scalar(0.0)), tape.leaf(ls, g), scalar(0.01));
  tape.backward(ad::sum(lp));
  CHECK(g(0, 0) == 0.0);
  CHECK(lp.value()(0, 0) == Approx(naive_log_prob(0, -3.0, 0.01)).epsilon(1e-9));
}

TEST_CASE("tanh-Gaussian tape and tape-free forms agree") {
  Rng rng(1);
  const Tanh dist;
  const Matrix<double> mu = randn(6, 3, rng), ls = randn(6, 3, rng, 0.5), u = randn(6, 3, rng);
  const Matrix<double> off = dist.log_prob(mu, ls, u);
  ad::Tape<double> tape;
  const auto on = dist.log_prob(tape.constant(mu), tape.constant(ls), tape.constant(u));
  REQUIRE(on.rows() == 6);
  REQUIRE(on.cols() == 1);
  CHECK((on.value() - off).cwiseAbs().maxCoeff() < 1e-12);
  for (Index i = 0; i < 6; ++i) CHECK(dist.log_prob_row(mu, ls, u, i) == Approx(off(i, 0)));
  CHECK((Tanh::mode(tape.constant(mu)).value() - Tanh::mode(mu)).cwiseAbs().maxCoeff() < 1e-15);
  CHECK(Tanh::mode(mu)(2, 1) == Approx(std::tanh(mu(2, 1))));
  const Matrix<double> a = Tanh::mode(mu);
  CHECK((Tanh::unsquash(a) - mu).cwiseAbs().maxCoeff() < 1e-9);
  const Matrix<float> one = Matrix<float>::Ones(1, 1);
  CHECK(std::isfinite(Tanh::unsquash(one)(0, 0)));
}

TEST_CASE("the reparameterised tanh-Gaussian sample and its log-density have correct gradients") {
  Rng rng(2);
  const Tanh dist;
  Matrix<double> mu = randn(4, 2, rng), ls = randn(4, 2, rng, 0.3);
  const Matrix<double> eps = randn(4, 2, rng), w = randn(4, 2, rng);
  using Leaves = std::span<const ad::Var<double>>;
  // The sample is tanh(mu + sigma eps) with the given noise.
  {
    ad::Tape<double> tape;
    const auto s = dist.sample(tape.constant(mu), tape.constant(ls), eps);
    const Matrix<double> expected_u = mu.array() + ls.array().exp() * eps.array();
    CHECK((s.u.value() - expected_u).cwiseAbs().maxCoeff() < 1e-12);
    CHECK((s.a.value() - Matrix<double>(expected_u.array().tanh())).cwiseAbs().maxCoeff() < 1e-12);
  }
  // d/d(mu, log_std) of a weighted sum of actions.
  CHECK(ad::gradcheck(
            [&](ad::Tape<double>& t, Leaves l) {
              return ad::sum(dist.sample(l[0], l[1], eps).a * t.constant(w));
            },
            {&mu, &ls}) < 1e-5);
  // d/d(mu, log_std) of the log-density of the reparameterised sample (SAC's entropy term).
  CHECK(ad::gradcheck(
            [&](ad::Tape<double>& t, Leaves l) {
              const auto s = dist.sample(l[0], l[1], eps);
              return ad::sum(dist.log_prob(l[0], l[1], s.u) * t.constant(w.col(0)));
            },
            {&mu, &ls}) < 1e-5);
  // d/d(mu, log_std, u) of the log-density at a free u.
  Matrix<double> u = randn(4, 2, rng, 2.0);
  CHECK(ad::gradcheck(
            [&](ad::Tape<double>&, Leaves l) { return ad::sum(dist.log_prob(l[0], l[1], l[2])); },
            {&mu, &ls, &u}) < 1e-5);
}

TEST_CASE("tanh-Gaussian samples have the Gaussian's moments before squashing") {
  Rng rng(3);
  const Tanh dist;
  const int n = 100000;
  Matrix<double> mu(n, 2), ls(n, 2);
  mu.col(0).setConstant(0.4);
  mu.col(1).setConstant(-1.0);
  ls.col(0).setConstant(std::log(0.3));
  ls.col(1).setConstant(std::log(1.2));
  const auto s = dist.sample(mu, ls, rng);
  CHECK(s.u.col(0).mean() == Approx(0.4).margin(4 * 0.3 / std::sqrt(n)));
  CHECK(s.u.col(1).mean() == Approx(-1.0).margin(4 * 1.2 / std::sqrt(n)));
  const double var0 = (s.u.col(0).array() - s.u.col(0).mean()).square().mean();
  CHECK(std::sqrt(var0) == Approx(0.3).epsilon(0.01));
  CHECK(s.a.cwiseAbs().maxCoeff() < 1.0);
  // E[tanh(u)] against numerical integration of tanh against the Gaussian density.
  double expected = 0;
  const int m = 20000;
  for (int i = 0; i < m; ++i) {
    const double z = -8.0 + (i + 0.5) * (16.0 / m);
    expected += std::tanh(0.4 + 0.3 * z) * std::exp(-0.5 * z * z) /
                std::sqrt(2 * std::numbers::pi) * (16.0 / m);
  }
  CHECK(s.a.col(0).mean() == Approx(expected).margin(0.005));
  // The tape sample draws its noise from the Rng as well.
  ad::Tape<double> tape;
  const auto st =
      dist.sample(tape.constant(mu.topRows(1000)), tape.constant(ls.topRows(1000)), rng);
  CHECK(st.u.value().col(0).mean() == Approx(0.4).margin(0.05));
}
