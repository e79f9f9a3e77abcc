// The objectives the trainers are composed from (apes/algo/objectives.hpp), each against its
// formula written out by hand: values, and gradients where the objective's point is where the
// gradient goes (the prior's logits, the policy's logits, log alpha).
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "apes/algo/objectives.hpp"
#include "apes/core/error.hpp"

using apes::Index;
using apes::MatrixR;
using apes::Real;
namespace ad = apes::ad;
namespace algo = apes::algo;

namespace {

MatrixR softmax_row(const MatrixR& l, Index r) {
  MatrixR p = (l.row(r).array() - l.row(r).maxCoeff()).exp().matrix();
  return p / p.sum();
}

double kl_row(const MatrixR& lp, const MatrixR& lq, Index r) {
  const MatrixR p = softmax_row(lp, r), q = softmax_row(lq, r);
  double kl = 0;
  for (Index k = 0; k < p.cols(); ++k) kl += double(p(0, k)) * std::log(double(p(0, k) / q(0, k)));
  return kl;
}

// A mask stand-in: its entropy is a fixed number on the tape.
struct FixedEntropy {
  double h;
  ad::Var<Real> entropy(ad::Tape<Real>& t) { return t.constant(MatrixR::Constant(1, 1, Real(h))); }
};

}  // namespace

TEST_CASE("PriorDistillation: the latent-level KL over valid rows and its gradient") {
  constexpr int K = 4;
  MatrixR pi(3, K), prior(3, K), valid(3, 1);
  pi << 0.5f, -1.0f, 2.0f, 0.0f, 1.0f, 1.0f, -0.5f, 0.3f, -2.0f, 0.7f, 0.1f, 1.5f;
  prior << 0.0f, 0.2f, 1.0f, -1.0f, 3.0f, -3.0f, 0.0f, 0.0f, 0.4f, 0.4f, -0.2f, 0.9f;
  valid << 1, 0, 1;  // the middle row is padding: it must not count
  ad::Tape<Real> t;
  MatrixR grad = MatrixR::Zero(3, K);
  const auto l0 = t.leaf(prior, grad);
  const auto kl = algo::PriorDistillation::latent_kl<K>(t, pi, l0, valid);
  const double expected = (kl_row(pi, prior, 0) + kl_row(pi, prior, 2)) / 2;
  CHECK(double(kl.value()(0, 0)) == Approx(expected).epsilon(1e-5));

  const algo::PriorDistillation d{0.5, 0.1};
  const auto loss = d.loss(kl);
  CHECK(double(loss.value()(0, 0)) == Approx(0.5 * expected).epsilon(1e-5));
  t.backward(loss);
  // d/d l0 of KL(p || softmax(l0)) = softmax(l0) - p per valid row, over the 2 valid rows.
  for (Index r = 0; r < 3; ++r) {
    const MatrixR g = r == 1 ? MatrixR::Zero(1, K)
                             : MatrixR(0.5 * (softmax_row(prior, r) - softmax_row(pi, r)) / 2);
    for (Index k = 0; k < K; ++k) CHECK(double(grad(r, k)) == Approx(g(0, k)).margin(1e-6));
  }
}

TEST_CASE("PriorDistillation: the mask's entropy enters with alpha_m, after the KL") {
  constexpr int K = 2;
  MatrixR pi(1, K), prior(1, K), valid = MatrixR::Ones(1, 1);
  pi << 1.0f, 0.0f;
  prior << 0.0f, 1.0f;
  ad::Tape<Real> t;
  const auto kl = algo::PriorDistillation::latent_kl<K>(t, pi, t.constant(prior), valid);
  FixedEntropy mask{2.5};
  const algo::PriorDistillation d{1.0, 0.1};
  const double k = kl.value()(0, 0);
  CHECK(double(d.loss(t, kl, mask).value()(0, 0)) == Approx(k + 0.25).epsilon(1e-6));
  const algo::PriorDistillation no_entropy{2.0, 0.0};
  CHECK(double(no_entropy.loss(t, kl, mask).value()(0, 0)) == Approx(2 * k).epsilon(1e-6));
}

TEST_CASE("PriorDistillation: the action-level KL is pi's weighted log-density minus the prior's") {
  MatrixR w(2, 2), c(2, 1), valid(2, 1), lp0(2, 1), lp1(2, 1);
  w << 0.25f, 0.75f, 0.6f, 0.4f;  // pi^H(z|x)
  c << -1.0f, 0.5f;               // sum_z pi^H(z|x) log pi(u_z)
  lp0 << -2.0f, -0.5f;            // log pi_0(u_0)
  lp1 << -1.5f, 0.25f;            // log pi_0(u_1)
  valid << 1, 1;
  ad::Tape<Real> t;
  MatrixR g0 = MatrixR::Zero(2, 1), g1 = MatrixR::Zero(2, 1);
  const std::vector<ad::Var<Real>> cols{t.leaf(lp0, g0), t.leaf(lp1, g1)};
  const auto kl = algo::PriorDistillation::action_kl(t, w, c, cols, valid);
  const double row0 = -1.0 - (0.25 * -2.0 + 0.75 * -1.5), row1 = 0.5 - (0.6 * -0.5 + 0.4 * 0.25);
  CHECK(double(kl.value()(0, 0)) == Approx((row0 + row1) / 2).epsilon(1e-6));
  t.backward(kl);
  // The prior's log-density of latent z gets -pi^H(z|x) / rows.
  CHECK(double(g0(0, 0)) == Approx(-0.25 / 2));
  CHECK(double(g1(0, 0)) == Approx(-0.75 / 2));
  CHECK(double(g0(1, 0)) == Approx(-0.6 / 2));
  CHECK(double(g1(1, 0)) == Approx(-0.4 / 2));
}

TEST_CASE("LatentKl: expected Q, the KLs to the prior and to the uniform, and their weights") {
  constexpr int K = 3;
  MatrixR logits(2, K), q(2, K), prior(2, K), valid(2, 1);
  logits << 0.0f, 1.0f, -1.0f, 2.0f, 0.0f, 0.0f;
  q << 1.0f, 2.0f, 3.0f, -1.0f, 0.0f, 4.0f;
  prior << 0.0f, 0.0f, 0.0f, 1.0f, 1.0f, -1.0f;
  valid << 1, 1;
  double eq = 0, klu = 0;
  for (Index r = 0; r < 2; ++r) {
    const MatrixR p = softmax_row(logits, r);
    for (Index k = 0; k < K; ++k) {
      eq += double(p(0, k) * q(r, k)) / 2;
      klu += double(p(0, k)) * std::log(double(p(0, k)) * K) / 2;
    }
  }
  const double kl0 = (kl_row(logits, prior, 0) + kl_row(logits, prior, 1)) / 2;
  const algo::LatentKl<K> objective{0.1, 0.01};
  {
    ad::Tape<Real> t;
    const auto v = objective(t, t.constant(logits), q, &prior, valid);
    CHECK(v.q_mean == Approx(eq).epsilon(1e-5));
    CHECK(v.kl_uniform == Approx(klu).epsilon(1e-4));
    CHECK(v.kl_prior == Approx(kl0).epsilon(1e-4));
    CHECK(double(v.loss.value()(0, 0)) == Approx(-eq + 0.1 * kl0 + 0.01 * klu).epsilon(1e-5));
  }
  {
    // Without a prior the uniform takes the prior's weight too.
    ad::Tape<Real> t;
    const auto v = objective(t, t.constant(logits), q, nullptr, valid);
    CHECK(v.kl_prior == 0);
    CHECK(double(v.loss.value()(0, 0)) == Approx(-eq + 0.11 * klu).epsilon(1e-5));
  }
  {
    // The gradient reaches the logits: d(-E_q[Q])/dl_k = -p_k (Q_k - E_p[Q]) per row, / rows.
    ad::Tape<Real> t;
    MatrixR grad = MatrixR::Zero(2, K);
    const algo::LatentKl<K> q_only{0.0, 0.0};
    const auto v = q_only(t, t.leaf(logits, grad), q, nullptr, valid);
    t.backward(v.loss);
    for (Index r = 0; r < 2; ++r) {
      const MatrixR p = softmax_row(logits, r);
      const double mean = (p.array() * q.row(r).array()).sum();
      for (Index k = 0; k < K; ++k)
        CHECK(double(grad(r, k)) == Approx(-p(0, k) * (q(r, k) - mean) / 2).margin(1e-6));
    }
  }
}

TEST_CASE("ActionKl: one latent's term and the KL to the uniform box") {
  const algo::ActionKl objective{0.5, 0.25, 3};
  ad::Tape<Real> t;
  MatrixR q(2, 1), logp(2, 1), logp0(2, 1);
  q << 1.0f, -2.0f;
  logp << -1.0f, 0.5f;
  logp0 << -3.0f, 0.0f;
  const double ln2 = std::numbers::ln2;
  const auto with = objective.term(t.constant(q), t.constant(logp), nullptr);
  const auto lp0 = t.constant(logp0);
  const auto prior = objective.term(t.constant(q), t.constant(logp), &lp0);
  for (Index r = 0; r < 2; ++r) {
    const double klu = logp(r, 0) + 3 * ln2;
    CHECK(double(with.value()(r, 0)) == Approx(q(r, 0) - 0.25 * klu).epsilon(1e-6));
    CHECK(double(prior.value()(r, 0)) ==
          Approx(q(r, 0) - 0.25 * klu - 0.5 * (logp(r, 0) - logp0(r, 0))).epsilon(1e-6));
  }
  CHECK(objective.kl_uniform(-2.0) == Approx(-2.0 + 3 * ln2));
}

TEST_CASE("Temperature: alpha falls when the entropy is above the target, rises below it") {
  algo::Temperature<Real> temperature(1.0, -1.0, 0.1);
  CHECK(temperature.alpha() == Approx(1.0));
  CHECK(temperature.target_entropy() == -1.0);
  CHECK(temperature.parameters().size() == 1);
  // mean log pi = 0.5: entropy -0.5 above the target -1; the gradient -(0.5 - 1) > 0 lowers alpha.
  const double lower = temperature.step(0.5, "step 1");
  CHECK(lower == Approx(std::exp(-0.1)).epsilon(1e-4));  // Adam's first step moves by lr
  CHECK(temperature.alpha() == lower);
  // mean log pi = 3: entropy -3 below the target -1: gradient -(3 - 1) < 0 raises alpha.
  algo::Temperature<Real> low_entropy(1.0, -1.0, 0.1);
  CHECK(low_entropy.step(3.0, "step 1") == Approx(std::exp(0.1)).epsilon(1e-4));
  // The SAC term of one action: q - alpha log pi.
  ad::Tape<Real> t;
  MatrixR q = MatrixR::Constant(1, 1, 2.0f), logp = MatrixR::Constant(1, 1, -0.5f);
  const auto term = algo::Temperature<Real>::term(t.constant(q), t.constant(logp), Real(0.5));
  CHECK(double(term.value()(0, 0)) == Approx(2.25));
}

TEST_CASE("Temperature: a non-finite gradient stops before the step, and a bad alpha is refused") {
  algo::Temperature<Real> temperature(0.5, -2.0, 0.1);
  try {
    temperature.step(std::numeric_limits<double>::quiet_NaN(), "update 7");
    FAIL("a NaN mean log-density must stop training");
  } catch (const apes::Error& e) {
    const std::string what = e.what();
    CHECK(what.find("numerical fault in temperature") != std::string::npos);
    CHECK(what.find("update 7") != std::string::npos);
  }
  CHECK(temperature.alpha() == Approx(0.5));  // unchanged
  CHECK_THROWS_AS(algo::Temperature<Real>(0.0, -1.0, 0.1), apes::Error);
  CHECK_THROWS_AS(algo::Temperature<Real>(-1.0, -1.0, 0.1), apes::Error);
}
