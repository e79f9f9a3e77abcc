#include <catch2/catch.hpp>
#include <cmath>
#include <span>
#include <vector>

#include "apes/dist.hpp"

using apes::Categorical;
using apes::Index;
using apes::Matrix;
using apes::Rng;
namespace ad = apes::ad;

namespace {
Matrix<double> random_logits(Index n, Index k, Rng& rng, double scale = 2.0) {
  Matrix<double> m(n, k);
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = scale * rng.normal();
  return m;
}
Matrix<double> log_of(std::initializer_list<double> probs) {
  Matrix<double> m(1, static_cast<Index>(probs.size()));
  Index j = 0;
  for (double p : probs) m(0, j++) = std::log(p);
  return m;
}
}  // namespace

TEST_CASE("categorical KL matches closed forms for known distributions") {
  // KL(p||q) = sum p log(p / q)
  const double kl2 = 0.5 * std::log(0.5 / 0.25) + 0.5 * std::log(0.5 / 0.75);
  const double kl3 =
      0.7 * std::log(0.7 / 0.2) + 0.2 * std::log(0.2 / 0.3) + 0.1 * std::log(0.1 / 0.5);
  // Logits are log-probabilities shifted by an arbitrary constant per row.
  Matrix<double> p2 = log_of({0.5, 0.5}).array() + 3.0, q2 = log_of({0.25, 0.75}).array() - 1.0;
  const Matrix<double> p3 = log_of({0.7, 0.2, 0.1}), q3 = log_of({0.2, 0.3, 0.5});
  CHECK(Categorical<2>::kl(p2, q2)(0, 0) == Approx(kl2).epsilon(1e-12));
  CHECK(Categorical<3>::kl(p3, q3)(0, 0) == Approx(kl3).epsilon(1e-12));
  ad::Tape<double> tape;
  CHECK(Categorical<3>::kl(tape.constant(p3), tape.constant(q3)).value()(0, 0) ==
        Approx(kl3).epsilon(1e-12));
  // Against a point mass the KL is -log q(k).
  Matrix<double> point(1, 3);
  point << 40.0, 0.0, 0.0;  // p = (1, ~4e-18, ~4e-18)
  CHECK(Categorical<3>::kl(point, q3)(0, 0) == Approx(-std::log(0.2)).epsilon(1e-9));
}

TEST_CASE("the entropy of a uniform categorical is log K") {
  Matrix<double> logits(3, 10);
  logits.row(0).setConstant(0.0);
  logits.row(1).setConstant(3.7);
  logits.row(2).setConstant(-50.0);
  const Matrix<double> h = Categorical<10>::entropy(logits);
  for (Index i = 0; i < 3; ++i) CHECK(h(i, 0) == Approx(std::log(10.0)).epsilon(1e-12));
  ad::Tape<double> tape;
  const auto ht = Categorical<10>::entropy(tape.constant(logits));
  CHECK(ht.rows() == 3);
  CHECK(ht.value()(1, 0) == Approx(std::log(10.0)).epsilon(1e-12));
  // A known non-uniform entropy: p = (0.7, 0.2, 0.1).
  const double h3 = -(0.7 * std::log(0.7) + 0.2 * std::log(0.2) + 0.1 * std::log(0.1));
  CHECK(Categorical<3>::entropy(log_of({0.7, 0.2, 0.1}))(0, 0) == Approx(h3).epsilon(1e-12));
}

TEST_CASE("categorical KL is non-negative on random inputs and zero for identical logits") {
  Rng rng(1);
  const Matrix<double> p = random_logits(500, 10, rng), q = random_logits(500, 10, rng);
  const Matrix<double> kl = Categorical<10>::kl(p, q);
  CHECK(kl.minCoeff() >= 0.0);
  CHECK(kl.maxCoeff() > 0.1);
  const Matrix<double> self = Categorical<10>::kl(p, p);
  CHECK(self.cwiseAbs().maxCoeff() < 1e-12);
  ad::Tape<double> tape;
  const auto kt = Categorical<10>::kl(tape.constant(p), tape.constant(q));
  CHECK((kt.value() - kl).cwiseAbs().maxCoeff() < 1e-12);
  const auto st = Categorical<10>::kl(tape.constant(p), tape.constant(p));
  CHECK(st.value().cwiseAbs().maxCoeff() < 1e-12);
  // float agrees with double.
  const Matrix<float> pf = p.cast<float>(), qf = q.cast<float>();
  CHECK((Categorical<10>::kl(pf, qf).cast<double>() - kl).cwiseAbs().maxCoeff() < 1e-4);
}

TEST_CASE("categorical probabilities and log-probabilities are consistent") {
  Rng rng(2);
  const Matrix<double> logits = random_logits(20, 5, rng);
  const Matrix<double> p = Categorical<5>::probs(logits);
  const Matrix<double> logp = Categorical<5>::log_probs(logits);
  CHECK((p.rowwise().sum().array() - 1.0).abs().maxCoeff() < 1e-12);
  CHECK((p.array().log() - logp.array()).abs().maxCoeff() < 1e-12);
  std::vector<Index> z(20);
  for (Index i = 0; i < 20; ++i) z[static_cast<std::size_t>(i)] = i % 5;
  const Matrix<double> lp = Categorical<5>::log_prob(logits, z);
  ad::Tape<double> tape;
  const auto lpt = Categorical<5>::log_prob(tape.constant(logits), z);
  for (Index i = 0; i < 20; ++i) {
    CHECK(lp(i, 0) == Approx(logp(i, i % 5)).epsilon(1e-12));
    CHECK(lpt.value()(i, 0) == Approx(logp(i, i % 5)).epsilon(1e-12));
  }
  CHECK((Categorical<5>::probs(tape.constant(logits)).value() - p).cwiseAbs().maxCoeff() < 1e-12);
  CHECK_THROWS_WITH(Categorical<4>::probs(logits), Catch::Contains("5 columns"));
  std::vector<Index> bad(20, 5);
  CHECK_THROWS_AS(Categorical<5>::log_prob(logits, bad), apes::Error);
}

TEST_CASE("categorical tape gradients match central differences") {
  Rng rng(3);
  Matrix<double> p = random_logits(4, 6, rng), q = random_logits(4, 6, rng);
  const Matrix<double> w = random_logits(4, 1, rng, 1.0);
  const std::vector<Index> z{0, 3, 5, 2};
  auto weighted = [&](ad::Tape<double>& tape, ad::Var<double> col) {
    return ad::sum(col * tape.constant(w));
  };
  using Leaves = std::span<const ad::Var<double>>;
  CHECK(ad::gradcheck([&](ad::Tape<double>& t,
                          Leaves l) { return weighted(t, Categorical<6>::kl(l[0], l[1])); },
                      {&p, &q}) < 1e-5);
  CHECK(ad::gradcheck([&](ad::Tape<double>& t,
                          Leaves l) { return weighted(t, Categorical<6>::entropy(l[0])); },
                      {&p}) < 1e-5);
  CHECK(ad::gradcheck([&](ad::Tape<double>& t,
                          Leaves l) { return weighted(t, Categorical<6>::log_prob(l[0], z)); },
                      {&p}) < 1e-5);
  CHECK(
      ad::gradcheck([&](ad::Tape<double>& t,
                        Leaves l) { return ad::sum(Categorical<6>::probs(l[0]) * t.constant(q)); },
                    {&p}) < 1e-5);
}

TEST_CASE("categorical samples follow the probabilities and the mode is the argmax") {
  Rng rng(4);
  Matrix<double> logits(2, 4);
  logits << 0.0, 1.0, -1.0, 2.0,  //
      5.0, 5.0, 5.0, 5.0;
  const Matrix<double> p = Categorical<4>::probs(logits);
  const int n = 200000;
  std::vector<int> count(4, 0);
  for (int i = 0; i < n; ++i)
    ++count[static_cast<std::size_t>(Categorical<4>::sample(logits, 0, rng))];
  for (Index k = 0; k < 4; ++k) {
    const double freq = count[static_cast<std::size_t>(k)] / double(n);
    const double sd = std::sqrt(p(0, k) * (1 - p(0, k)) / n);
    CHECK(std::abs(freq - p(0, k)) < 5 * sd);
  }
  CHECK(Categorical<4>::mode(logits, 0) == 3);
  const auto zs = Categorical<4>::sample(logits, rng);
  REQUIRE(zs.size() == 2);
  CHECK(zs[1] >= 0);
  CHECK(zs[1] < 4);
  // float logits sample too.
  const Matrix<float> lf = logits.cast<float>();
  CHECK(Categorical<4>::sample(lf, 0, rng) < 4);
}
