#include <catch2/catch.hpp>
#include <cmath>

#include "apes/nn.hpp"

using apes::Matrix;
using apes::nn::Parameter;
using apes::nn::ParameterList;

TEST_CASE("Polyak averaging moves the target a fraction tau towards the online values") {
  Parameter<double> t1("a", Matrix<double>{{1.0, 2.0}}), t2("b", Matrix<double>{{-4.0}});
  Parameter<double> o1("a", Matrix<double>{{3.0, 0.0}}), o2("b", Matrix<double>{{4.0}});
  ParameterList<double> target{&t1, &t2};
  apes::nn::ConstParameterList<double> online{&o1, &o2};
  apes::nn::polyak_update(target, online, 0.25);
  // (1 - 0.25) * target + 0.25 * online
  CHECK(t1.value(0, 0) == Approx(1.5));
  CHECK(t1.value(0, 1) == Approx(1.5));
  CHECK(t2.value(0, 0) == Approx(-2.0));
  CHECK(o1.value(0, 0) == 3.0);  // the online values are untouched
  apes::nn::polyak_update(target, online, 0.0);
  CHECK(t2.value(0, 0) == Approx(-2.0));
  apes::nn::hard_update(target, online);
  CHECK(t1.value == o1.value);
  CHECK(t2.value == o2.value);
}

TEST_CASE("repeated Polyak updates converge geometrically to the online network") {
  apes::Rng rng(4);
  apes::nn::Mlp<float> online({.in = 3, .hidden = {8}, .out = 2}, rng, "q");
  apes::nn::Mlp<float> target({.in = 3, .hidden = {8}, .out = 2}, rng, "q");
  const float gap0 = (target.layers()[0].weight.value - online.layers()[0].weight.value).norm();
  for (int i = 0; i < 100; ++i)
    apes::nn::polyak_update(target.parameters(), online.parameters(), 0.05);
  const float gap = (target.layers()[0].weight.value - online.layers()[0].weight.value).norm();
  CHECK(gap == Approx(gap0 * std::pow(0.95, 100)).epsilon(1e-3));
}

TEST_CASE("a copied Mlp is an independent target network") {
  apes::Rng rng(6);
  apes::nn::Mlp<float> online({.in = 2, .hidden = {4}, .out = 1}, rng, "q");
  apes::nn::Mlp<float> target = online;
  const auto tp = target.parameters(), op = online.parameters();
  REQUIRE(tp.size() == op.size());
  for (std::size_t i = 0; i < tp.size(); ++i) {
    CHECK(tp[i] != op[i]);
    CHECK(tp[i]->value == op[i]->value);
    CHECK(tp[i]->name == op[i]->name);
  }
  const apes::Matrix<float> before = target.layers()[0].weight.value;
  online.layers()[0].weight.value.array() += 1.0f;
  CHECK(target.layers()[0].weight.value == before);
  apes::nn::polyak_update(target.parameters(), online.parameters(), 0.5);
  CHECK(target.layers()[0].weight.value.isApprox((before.array() + 0.5f).matrix()));
}

TEST_CASE("Polyak averaging refuses mismatched lists and a tau outside zero to one") {
  Parameter<double> a("a", 2, 2), b("b", 2, 3);
  ParameterList<double> one{&a}, other{&b}, two{&a, &a};
  CHECK_THROWS_WITH(apes::nn::polyak_update(one, other, 0.5), Catch::Contains("differ in shape"));
  CHECK_THROWS_WITH(apes::nn::polyak_update(one, two, 0.5), Catch::Contains("length"));
  CHECK_THROWS_AS(apes::nn::polyak_update(one, one, 1.5), apes::Error);
}

TEST_CASE("gradient clipping scales to the global norm and returns the norm before clipping") {
  Parameter<double> a("a", 1, 2), b("b", 2, 1);
  a.grad << 3, 0;
  b.grad << 0, 4;  // global norm 5
  ParameterList<double> list{&a, &b};
  CHECK(apes::nn::grad_norm(list) == Approx(5.0));
  CHECK(apes::nn::clip_grad_norm(list, 10.0) == Approx(5.0));
  CHECK(a.grad(0, 0) == 3.0);  // below the threshold: untouched
  CHECK(apes::nn::clip_grad_norm(list, 1.0) == Approx(5.0));
  CHECK(a.grad(0, 0) == Approx(0.6));
  CHECK(b.grad(1, 0) == Approx(0.8));
  CHECK(apes::nn::grad_norm(list) == Approx(1.0));
  a.grad(0, 1) = std::numeric_limits<double>::infinity();
  CHECK(std::isinf(apes::nn::clip_grad_norm(list, 1.0)));
  CHECK(b.grad(1, 0) == Approx(0.8));  // a non-finite norm leaves the gradients alone
  CHECK_THROWS_AS(apes::nn::clip_grad_norm(list, 0.0), apes::Error);
}

TEST_CASE("zero_grad clears every gradient of a list") {
  apes::Rng rng(5);
  apes::nn::Mlp<double> net({.in = 2, .hidden = {3}, .out = 1}, rng);
  for (auto* p : net.parameters()) p->grad.setOnes();
  apes::nn::zero_grad(net.parameters());
  for (auto* p : net.parameters()) CHECK(p->grad.isZero());
  CHECK(apes::nn::parameter_count(net.parameters()) == 2 * 3 + 3 + 3 * 1 + 1);
  apes::nn::Linear<double> extra(1, 1, rng, apes::nn::Init::GlorotUniform, "extra");
  const auto both = apes::nn::concat(net.parameters(), extra.parameters());
  REQUIRE(both.size() == 6);
  CHECK(both.back()->name == "extra.bias");
}
