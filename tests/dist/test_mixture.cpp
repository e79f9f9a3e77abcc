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
Matrix<double> pack(const std::vector<Matrix<double>>& parts) {
  Matrix<double> out(parts[0].rows(), parts[0].cols() * static_cast<Index>(parts.size()));
  for (std::size_t z = 0; z < parts.size(); ++z)
    out.middleCols(static_cast<Index>(z) * parts[0].cols(), parts[0].cols()) = parts[z];
  return out;
}
double normal_pdf(double x, double mu, double sigma) {
  const double z = (x - mu) / sigma;
  return std::exp(-0.5 * z * z) / (sigma * std::sqrt(2 * std::numbers::pi));
}
}  // namespace

TEST_CASE("a mixture with one component is the single tanh-Gaussian density") {
  Rng rng(1);
  const Tanh dist;
  const Matrix<double> mu = randn(5, 3, rng), ls = randn(5, 3, rng, 0.4), u = randn(5, 3, rng);
  const Matrix<double> logits = randn(5, 1, rng);  // any logit: one component has weight 1
  const std::vector<Matrix<double>> mus{mu}, lss{ls};
  const Matrix<double> mix = apes::mixture_log_prob<double>(dist, logits, mus, lss, u);
  CHECK((mix - dist.log_prob(mu, ls, u)).cwiseAbs().maxCoeff() < 1e-12);
  ad::Tape<double> tape;
  const std::vector<ad::Var<double>> vm{tape.constant(mu)}, vl{tape.constant(ls)};
  const auto mt =
      apes::mixture_log_prob<double>(dist, tape.constant(logits), vm, vl, tape.constant(u));
  CHECK((mt.value() - dist.log_prob(mu, ls, u)).cwiseAbs().maxCoeff() < 1e-12);
}

TEST_CASE("a mixture of identical components is that component whatever the weights") {
  Rng rng(2);
  const Tanh dist;
  const Matrix<double> mu = randn(4, 2, rng), ls = randn(4, 2, rng, 0.4), u = randn(4, 2, rng);
  const std::vector<Matrix<double>> mus(10, mu), lss(10, ls);
  const Matrix<double> mix =
      apes::mixture_log_prob<double>(dist, randn(4, 10, rng, 3.0), mus, lss, u);
  CHECK((mix - dist.log_prob(mu, ls, u)).cwiseAbs().maxCoeff() < 1e-10);
}

TEST_CASE("the mixture log-density matches a direct two-component computation") {
  // pi(a) = [w1 N(u; m1, s1) + w2 N(u; m2, s2)] / (1 - tanh(u)^2),  u = atanh(a)
  const Tanh dist;
  const double w1 = 0.3, w2 = 0.7, m1 = -0.5, s1 = 0.4, m2 = 0.8, s2 = 0.2, u = 0.6;
  const double expected = std::log(w1 * normal_pdf(u, m1, s1) + w2 * normal_pdf(u, m2, s2)) -
                          std::log(1 - std::tanh(u) * std::tanh(u));
  Matrix<double> logits(1, 2);
  logits << std::log(w1) + 5, std::log(w2) + 5;
  const std::vector<Matrix<double>> mus{Matrix<double>::Constant(1, 1, m1),
                                        Matrix<double>::Constant(1, 1, m2)};
  const std::vector<Matrix<double>> lss{Matrix<double>::Constant(1, 1, std::log(s1)),
                                        Matrix<double>::Constant(1, 1, std::log(s2))};
  const Matrix<double> uu = Matrix<double>::Constant(1, 1, u);
  CHECK(apes::mixture_log_prob<double>(dist, logits, mus, lss, uu)(0, 0) ==
        Approx(expected).epsilon(1e-10));
  // The 1-D mixture density integrates to one over a in (-1, 1).
  double total = 0;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    const double a = -1.0 + (i + 0.5) * (2.0 / n);
    const Matrix<double> ua = Matrix<double>::Constant(1, 1, std::atanh(a));
    total += std::exp(apes::mixture_log_prob<double>(dist, logits, mus, lss, ua)(0, 0)) * (2.0 / n);
  }
  CHECK(total == Approx(1.0).margin(2e-4));
}

TEST_CASE("mixture tape, tape-free and packed forms agree and stay finite far from every mode") {
  Rng rng(3);
  const Tanh dist;
  const Index n = 6, k = 4, d = 3;
  std::vector<Matrix<double>> mus, lss;
  for (Index z = 0; z < k; ++z) {
    mus.push_back(randn(n, d, rng));
    lss.push_back(randn(n, d, rng, 0.3));
  }
  const Matrix<double> logits = randn(n, k, rng), u = randn(n, d, rng);
  const Matrix<double> separate = apes::mixture_log_prob<double>(dist, logits, mus, lss, u);
  const Matrix<double> packed = apes::mixture_log_prob(dist, logits, pack(mus), pack(lss), u);
  CHECK((separate - packed).cwiseAbs().maxCoeff() < 1e-12);
  for (Index i = 0; i < n; ++i)
    CHECK(apes::mixture_log_prob_row<double>(dist, logits, mus, lss, u, i) ==
          Approx(separate(i, 0)));
  ad::Tape<double> tape;
  std::vector<ad::Var<double>> vm, vl;
  for (Index z = 0; z < k; ++z) {
    vm.push_back(tape.constant(mus[static_cast<std::size_t>(z)]));
    vl.push_back(tape.constant(lss[static_cast<std::size_t>(z)]));
  }
  const auto on =
      apes::mixture_log_prob<double>(dist, tape.constant(logits), vm, vl, tape.constant(u));
  CHECK((on.value() - separate).cwiseAbs().maxCoeff() < 1e-12);
  const auto on_packed =
      apes::mixture_log_prob(dist, tape.constant(logits), tape.constant(pack(mus)),
                             tape.constant(pack(lss)), tape.constant(u));
  CHECK((on_packed.value() - separate).cwiseAbs().maxCoeff() < 1e-12);

  // Every component's log-density is about -1e4 here: a naive log(sum(exp)) would give -inf.
  const Matrix<double> far = Matrix<double>::Constant(n, d, 3.0);
  std::vector<Matrix<double>> narrow(static_cast<std::size_t>(k),
                                     Matrix<double>::Constant(n, d, std::log(0.02)));
  const Matrix<double> lp = apes::mixture_log_prob<double>(dist, logits, mus, narrow, far);
  CHECK(lp.allFinite());
  CHECK(lp.maxCoeff() < -1000);
  CHECK_THROWS_AS(apes::mixture_log_prob<double>(dist, randn(n, k + 1, rng), mus, lss, u),
                  apes::Error);
}

TEST_CASE("mixture log-density gradients match central differences") {
  Rng rng(4);
  const Tanh dist;
  const Index n = 3, k = 3, d = 2;
  Matrix<double> logits = randn(n, k, rng), means = randn(n, k * d, rng),
                 log_stds = randn(n, k * d, rng, 0.3), u = randn(n, d, rng);
  using Leaves = std::span<const ad::Var<double>>;
  CHECK(ad::gradcheck(
            [&](ad::Tape<double>&, Leaves l) {
              return ad::sum(apes::mixture_log_prob(dist, l[0], l[1], l[2], l[3]));
            },
            {&logits, &means, &log_stds, &u}) < 1e-5);
  // The separate-components form, with one leaf per component.
  std::vector<Matrix<double>> mus, lss;
  for (Index z = 0; z < k; ++z) {
    mus.push_back(means.middleCols(z * d, d));
    lss.push_back(log_stds.middleCols(z * d, d));
  }
  std::vector<Matrix<double>*> inputs{&logits, &u};
  for (auto& m : mus) inputs.push_back(&m);
  for (auto& s : lss) inputs.push_back(&s);
  CHECK(ad::gradcheck(
            [&](ad::Tape<double>&, Leaves l) {
              const std::vector<ad::Var<double>> vm(l.begin() + 2, l.begin() + 2 + k);
              const std::vector<ad::Var<double>> vl(l.begin() + 2 + k, l.end());
              return ad::sum(apes::mixture_log_prob<double>(dist, l[0], vm, vl, l[1]));
            },
            std::span<Matrix<double>* const>(inputs)) < 1e-5);
}
