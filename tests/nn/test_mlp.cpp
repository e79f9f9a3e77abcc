#include <catch2/catch.hpp>
#include <cmath>
#include <span>
#include <vector>

#include "apes/nn.hpp"

using apes::Index;
using apes::Matrix;
using apes::Rng;
using apes::nn::Activation;
using apes::nn::Mlp;
using apes::nn::MlpConfig;
namespace ad = apes::ad;

namespace {
template <class S>
Matrix<S> random_matrix(Index r, Index c, Rng& rng) {
  Matrix<S> m(r, c);
  for (Index i = 0; i < m.size(); ++i) m.data()[i] = static_cast<S>(rng.normal());
  return m;
}
}  // namespace

TEST_CASE("Linear computes x W plus b on the tape and off it") {
  Rng rng(1);
  apes::nn::Linear<double> lin(4, 3, rng, apes::nn::Init::TorchDefault, "fc");
  const Matrix<double> x = random_matrix<double>(5, 4, rng);
  Matrix<double> expected = x * lin.weight.value;
  for (Index i = 0; i < 5; ++i) expected.row(i) += lin.bias.value.row(0);
  Matrix<double> y;
  apes::ad::GemmWorkspace<double> ws;
  lin.forward(x, y, ws);
  CHECK(y.isApprox(expected, 1e-12));
  ad::Tape<double> tape;
  const auto out = lin.forward(tape, tape.constant(x));
  CHECK(out.value().isApprox(expected, 1e-12));
  CHECK(lin.in() == 4);
  CHECK(lin.out() == 3);
}

TEST_CASE("the tape and tape-free Mlp forward passes agree") {
  for (Activation act : {Activation::Relu, Activation::Tanh, Activation::None}) {
    for (Activation output : {Activation::None, Activation::Tanh}) {
      Rng rng(2);
      Mlp<float> net({.in = 6, .hidden = {16, 8}, .out = 3, .activation = act, .output = output},
                     rng);
      const Matrix<float> x = random_matrix<float>(7, 6, rng);
      ad::Tape<float> tape;
      const Matrix<float> on_tape = net.forward(tape, tape.constant(x)).value();
      apes::nn::MlpWorkspace<float> ws;
      const Matrix<float>& off_tape = net.forward(x, ws);
      REQUIRE(off_tape.rows() == 7);
      REQUIRE(off_tape.cols() == 3);
      CHECK((on_tape - off_tape).cwiseAbs().maxCoeff() < 1e-5f);
      if (output == Activation::Tanh) CHECK(off_tape.cwiseAbs().maxCoeff() <= 1.0f);
      // A second call with another batch size reuses the workspace and gives the same rows.
      const Matrix<float> first_row = x.topRows(1);
      const Matrix<float>& one = net.forward(first_row, ws);
      REQUIRE(one.rows() == 1);
      CHECK((one.row(0) - on_tape.row(0)).cwiseAbs().maxCoeff() < 1e-5f);
    }
  }
}

TEST_CASE("the default Mlp is the paper's 512-512 ReLU module with a linear output") {
  const MlpConfig config{.in = 10, .out = 4};
  Rng rng(3);
  Mlp<float> net(config, rng, "pi");
  REQUIRE(net.layers().size() == 3);
  CHECK(net.layers()[0].out() == 512);
  CHECK(net.layers()[1].out() == 512);
  CHECK(net.layers()[2].out() == 4);
  CHECK(config.activation == Activation::Relu);
  CHECK(config.output == Activation::None);
  CHECK(config.init == apes::nn::Init::GlorotUniform);
  const auto params = net.parameters();
  REQUIRE(params.size() == 6);
  CHECK(params[0]->name == "pi.0.weight");
  CHECK(params[5]->name == "pi.2.bias");
  CHECK_THROWS_AS(Mlp<float>({.in = 0, .out = 1}, rng), apes::Error);
}

TEST_CASE("Mlp gradients match central differences in double") {
  for (Activation act : {Activation::Relu, Activation::Tanh}) {
    Rng rng(4);
    Mlp<double> net({.in = 3,
                     .hidden = {5, 4},
                     .out = 2,
                     .activation = act,
                     .output = Activation::Tanh,
                     .init = apes::nn::Init::TorchDefault},
                    rng);
    Matrix<double> x = random_matrix<double>(6, 3, rng);
    const Matrix<double> target = random_matrix<double>(6, 2, rng);
    auto loss = [&](ad::Tape<double>& tape, ad::Var<double> input) {
      return ad::mean(ad::square(net.forward(tape, input) - tape.constant(target)));
    };
    // With respect to every parameter (bound through Parameter::on) ...
    std::vector<ad::GradcheckInput> params;
    for (auto* p : net.parameters()) params.push_back({&p->value, &p->grad});
    const double param_err =
        ad::gradcheck([&](ad::Tape<double>& tape) { return loss(tape, tape.constant(x)); },
                      std::span<const ad::GradcheckInput>(params));
    CHECK(param_err < 1e-6);
    // ... and to the input.
    const double input_err = ad::gradcheck(
        [&](ad::Tape<double>& tape, std::span<const ad::Var<double>> leaves) {
          return loss(tape, leaves[0]);
        },
        {&x});
    CHECK(input_err < 1e-6);

    // Backward accumulates into Parameter::grad: a second pass doubles it.
    apes::nn::zero_grad(net.parameters());
    for (int pass = 0; pass < 2; ++pass) {
      ad::Tape<double> tape;
      tape.backward(loss(tape, tape.constant(x)));
    }
    const Matrix<double> twice = net.parameters()[0]->grad;
    apes::nn::zero_grad(net.parameters());
    ad::Tape<double> tape;
    tape.backward(loss(tape, tape.constant(x)));
    REQUIRE(net.parameters()[0]->grad.norm() > 0);
    CHECK(twice.isApprox(2 * net.parameters()[0]->grad, 1e-12));
  }
}

TEST_CASE("a small Mlp trained with Adam fits a smooth regression to low loss") {
  Rng rng(5);
  const Index n = 128;
  Matrix<float> x(n, 2), y(n, 1);
  for (Index i = 0; i < n; ++i) {
    x(i, 0) = static_cast<float>(rng.uniform(-2, 2));
    x(i, 1) = static_cast<float>(rng.uniform(-1, 1));
    y(i, 0) = std::sin(x(i, 0)) + 0.5f * x(i, 1) * x(i, 1);
  }
  Mlp<float> net({.in = 2, .hidden = {32, 32}, .out = 1}, rng, "reg");
  apes::nn::Adam<float> adam({.lr = 1e-2});
  ad::Tape<float> tape;
  float first = 0, last = 0;
  for (int step = 0; step < 400; ++step) {
    tape.clear();
    const auto pred = net.forward(tape, tape.constant(x));
    const auto loss = ad::mean(ad::square(pred - tape.constant(y)));
    apes::nn::zero_grad(net.parameters());
    tape.backward(loss);
    adam.step(net.parameters());
    if (step == 0) first = loss.value()(0, 0);
    last = loss.value()(0, 0);
  }
  // The target's variance is about 0.5; the untrained network is far off, the trained one close.
  INFO("first loss " << first << ", last loss " << last);
  CHECK(first > 0.1f);
  CHECK(last < 5e-3f);
  apes::nn::MlpWorkspace<float> ws;
  const float mse = (net.forward(x, ws) - y).squaredNorm() / static_cast<float>(n);
  CHECK(mse < 5e-3f);
}
