#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "apes/nn.hpp"

using apes::Matrix;
using apes::nn::Adam;
using apes::nn::AdamConfig;
using apes::nn::Parameter;
using apes::nn::ParameterList;

using apes::Index;

namespace {
// Sets the gradients, takes one step, returns the new value of element i.
double step_with(Adam<double>& adam, Parameter<double>& p, std::initializer_list<double> grads) {
  Index i = 0;
  for (double g : grads) p.grad.data()[i++] = g;
  ParameterList<double> list{&p};
  adam.step(list);
  return p.value(0, 0);
}
}  // namespace

TEST_CASE("Adam reproduces a hand-computed three-step example") {
  // lr = 0.1, beta1 = 0.9, beta2 = 0.999, eps = 1e-8; element 0 starts at 1.0 with gradients
  // 2, -1, 0.5; element 1 starts at 0.5 with gradients -0.3, 0.2, 0 (lr is shared).
  //
  // Element 0:
  // step 1: m = 0.1*2 = 0.2            v = 0.001*4 = 0.004
  //         mhat = 0.2/(1-0.9) = 2     vhat = 0.004/(1-0.999) = 4
  //         p = 1 - 0.1*2/(sqrt(4)+1e-8) = 1 - 0.0999999995 = 0.9000000005
  // step 2: m = 0.9*0.2 + 0.1*(-1) = 0.08          v = 0.999*0.004 + 0.001*1 = 0.004996
  //         mhat = 0.08/(1-0.81) = 0.421052631579  vhat = 0.004996/(1-0.998001) = 2.49924962481
  //         sqrt(vhat) = 1.58090152281
  //         p = 0.9000000005 - 0.1*0.421052631579/(1.58090152281+1e-8)
  //           = 0.9000000005 - 0.0266337037976 = 0.873366296702
  // step 3: m = 0.9*0.08 + 0.1*0.5 = 0.122         v = 0.999*0.004996 + 0.001*0.25 = 0.005241004
  //         mhat = 0.122/(1-0.729) = 0.450184501845
  //         vhat = 0.005241004/(1-0.997002999) = 1.74874949992, sqrt = 1.32240292646
  //         p = 0.873366296702 - 0.1*0.450184501845/1.32240292646
  //           = 0.873366296702 - 0.0340429145635 = 0.839323382139
  // Element 1:
  // step 1: m = -0.03, v = 9e-5, mhat = -0.3, vhat = 0.09: p = 0.5 + 0.1*0.3/(0.3+1e-8)
  //         = 0.5999999966667
  // step 2: m = 0.9*(-0.03) + 0.1*0.2 = -0.007, v = 0.999*9e-5 + 0.001*0.04 = 1.2991e-4
  //         mhat = -0.007/0.19 = -0.0368421052632, vhat = 1.2991e-4/0.001999 = 0.0649874937469
  //         sqrt = 0.254926447719: p = 0.5999999966667 + 0.1*0.0368421052632/0.254926447719
  //         = 0.5999999966667 + 0.0144520524047 = 0.6144520490714
  // step 3: g = 0: m = -0.0063, v = 0.999*1.2991e-4 = 1.2978009e-4
  //         mhat = -0.0063/0.271 = -0.0232472324723
  //         vhat = 1.2978009e-4/(1-0.999^3 = 0.002997001) = 0.0433033189, sqrt = 0.2080944951
  //         p = 0.6144520490714 + 0.1*0.0232472324723/0.2080944951 = 0.6256235274
  Parameter<double> p("w", Matrix<double>{{1.0, 0.5}});
  Adam<double> adam(AdamConfig{.lr = 0.1, .beta1 = 0.9, .beta2 = 0.999, .eps = 1e-8});

  CHECK(step_with(adam, p, {2.0, -0.3}) == Approx(0.9000000005).margin(1e-9));
  CHECK(p.value(0, 1) == Approx(0.5999999966667).margin(1e-9));
  CHECK(step_with(adam, p, {-1.0, 0.2}) == Approx(0.873366296702).margin(1e-9));
  CHECK(p.value(0, 1) == Approx(0.6144520490714).margin(1e-9));
  CHECK(step_with(adam, p, {0.5, 0.0}) == Approx(0.839323382139).margin(1e-9));
  CHECK(p.value(0, 1) == Approx(0.6256235274).margin(1e-9));
  CHECK(adam.steps() == 3);
}

TEST_CASE("Adam with coupled weight decay adds wd times the weight to the gradient") {
  // wd = 0.1, lr = 0.1, p0 = 1, gradients 2 then -1.
  // step 1: g = 2 + 0.1*1 = 2.1; m = 0.21, v = 0.00441; mhat = 2.1, vhat = 4.41;
  //         p = 1 - 0.1*2.1/(2.1+1e-8) = 0.900000000476
  // step 2: g = -1 + 0.1*0.900000000476 = -0.909999999952
  //         m = 0.189 - 0.0909999999952 = 0.0980000000048
  //         v = 0.999*0.00441 + 0.001*0.8281 = 0.00523368999991
  //         mhat = 0.0980000000048/0.19 = 0.515789473709, vhat = 0.00523369/0.001999 = 2.618154077
  //         sqrt = 1.61807109763: p = 0.900000000476 - 0.0318768113018 = 0.868123189174
  Parameter<double> p("w", Matrix<double>{{1.0}});
  Adam<double> adam(AdamConfig{.lr = 0.1, .weight_decay = 0.1});
  CHECK(step_with(adam, p, {2.0}) == Approx(0.900000000476).margin(1e-9));
  CHECK(step_with(adam, p, {-1.0}) == Approx(0.868123189174).margin(1e-9));
}

TEST_CASE("Adam with decoupled weight decay shrinks the weight before the Adam step") {
  // AdamW, wd = 0.1, lr = 0.1: step 1: p = 1*(1 - 0.01) - 0.0999999995 = 0.8900000005
  // step 2: p = 0.8900000005*0.99 - 0.0266337037976 = 0.854466296697 (moments as without decay)
  Parameter<double> p("w", Matrix<double>{{1.0}});
  Adam<double> adam(AdamConfig{.lr = 0.1, .weight_decay = 0.1, .decoupled_weight_decay = true});
  CHECK(step_with(adam, p, {2.0}) == Approx(0.8900000005).margin(1e-9));
  CHECK(step_with(adam, p, {-1.0}) == Approx(0.854466296697).margin(1e-9));
}

TEST_CASE("Adam in float agrees with Adam in double") {
  Parameter<float> pf("w", Matrix<float>{{1.0f, -2.0f, 0.25f}});
  Parameter<double> pd("w", Matrix<double>{{1.0, -2.0, 0.25}});
  Adam<float> af(AdamConfig{.lr = 0.05});
  Adam<double> ad(AdamConfig{.lr = 0.05});
  for (int t = 0; t < 20; ++t) {
    for (Index j = 0; j < 3; ++j) {
      const double g = std::sin(0.7 * t + static_cast<double>(j)) + 0.1 * pd.value(0, j);
      pd.grad(0, j) = g;
      pf.grad(0, j) = static_cast<float>(g);
    }
    af.step(ParameterList<float>{&pf});
    ad.step(ParameterList<double>{&pd});
  }
  for (Index j = 0; j < 3; ++j) CHECK(pf.value(0, j) == Approx(pd.value(0, j)).margin(1e-4));
}

TEST_CASE("Adam refuses a parameter list that changed since the first step") {
  Parameter<double> a("a", 1, 2), b("b", 2, 2);
  Adam<double> adam;
  adam.step(ParameterList<double>{&a, &b});
  CHECK_THROWS_AS(adam.step(ParameterList<double>{&a}), apes::Error);
  Parameter<double> c("c", 3, 2);
  CHECK_THROWS_WITH(adam.step(ParameterList<double>{&a, &c}), Catch::Contains("'c'"));
  CHECK_THROWS_AS(Adam<double>(AdamConfig{.beta1 = 1.0}), apes::Error);
}

TEST_CASE("Adam split over two threads gives the one-thread result bit for bit") {
  // Big enough to split (kParallelMin scalars), with sizes that are not multiples of a chunk.
  const Index rows[] = {300, 1, 129, 3};
  const Index cols[] = {300, 37, 7, 1};
  for (const bool coupled : {false, true}) {
    INFO("coupled weight decay " << coupled);
    const AdamConfig config{.lr = 0.01, .weight_decay = coupled ? 0.1 : 0.0};
    std::vector<Parameter<float>> one, two;
    one.reserve(4);
    two.reserve(4);
    for (std::size_t i = 0; i < 4; ++i) {
      Matrix<float> init(rows[i], cols[i]);
      for (Index j = 0; j < init.size(); ++j) init.data()[j] = std::cos(0.37f * float(j + i));
      one.emplace_back("p" + std::to_string(i), init);
      two.emplace_back("p" + std::to_string(i), init);
    }
    ParameterList<float> l1, l2;
    for (std::size_t i = 0; i < 4; ++i) {
      l1.push_back(&one[i]);
      l2.push_back(&two[i]);
    }
    Index total = 0;
    for (auto* p : l1) total += p->value.size();
    REQUIRE(total >= Adam<float>::kParallelMin);
    Adam<float> a1(config), a2(config);
    apes::ad::GemmWorkspace<float> ws;
    const int threads = Eigen::nbThreads();
    for (int t = 0; t < 4; ++t) {
      for (std::size_t i = 0; i < 4; ++i)
        for (Index j = 0; j < one[i].grad.size(); ++j)
          one[i].grad.data()[j] = two[i].grad.data()[j] = std::sin(0.11f * float(j) + float(t));
      Eigen::setNbThreads(1);
      a1.step(l1);
      Eigen::setNbThreads(2);
#ifdef EIGEN_HAS_OPENMP
      REQUIRE(Eigen::nbThreads() == 2);  // the split path runs
#endif
      a2.step(l2, ws);
    }
    Eigen::setNbThreads(threads);
    for (std::size_t i = 0; i < 4; ++i) {
      INFO(one[i].name);
      CHECK(one[i].value == two[i].value);
      CHECK(a1.first_moments()[i] == a2.first_moments()[i]);
      CHECK(a1.second_moments()[i] == a2.second_moments()[i]);
    }
    CHECK(one[0].value != Matrix<float>::Zero(300, 300));
  }
}

TEST_CASE("Adam at AVX-512's width gives the AVX2 width's bits for every length and tail") {
  using apes::ad::GemmKernel;
  using apes::ad::set_gemm_kernel;
  if (!set_gemm_kernel(GemmKernel::avx512)) {
    WARN("this CPU or build has no AVX-512 path: nothing to compare");
    return;
  }
  // Every length 1 .. 40 (tails of 0 .. 15 scalars after whole 16-lane packets), lengths around
  // a chunk (512) and a parameter of several chunks, with gradients over nine orders of magnitude.
  std::vector<Index> sizes;
  for (Index n = 1; n <= 40; ++n) sizes.push_back(n);
  for (Index n : {511, 512, 513, 1000, 1551}) sizes.push_back(n);
  const AdamConfig configs[] = {
      {.lr = 0.01},
      {.lr = 0.01, .weight_decay = 0.1},
      {.lr = 0.01, .weight_decay = 0.1, .decoupled_weight_decay = true},
      {.lr = 3e-4, .beta1 = 0.5, .beta2 = 0.9, .eps = 1e-4}};
  for (const AdamConfig& config : configs) {
    INFO("weight decay " << config.weight_decay << " decoupled " << config.decoupled_weight_decay
                         << " lr " << config.lr);
    std::vector<Parameter<float>> wide, narrow;
    wide.reserve(sizes.size());
    narrow.reserve(sizes.size());
    ParameterList<float> lw, ln;
    for (std::size_t i = 0; i < sizes.size(); ++i) {
      Matrix<float> init(1, sizes[i]);
      for (Index j = 0; j < init.size(); ++j) init.data()[j] = std::cos(0.37f * float(j + i));
      wide.emplace_back("p" + std::to_string(i), init);
      narrow.emplace_back("p" + std::to_string(i), init);
    }
    for (std::size_t i = 0; i < sizes.size(); ++i) {
      lw.push_back(&wide[i]);
      ln.push_back(&narrow[i]);
    }
    const Matrix<float> before = wide.back().value;
    Adam<float> aw(config), an(config);
    for (int t = 0; t < 5; ++t) {
      for (std::size_t i = 0; i < sizes.size(); ++i)
        for (Index j = 0; j < sizes[i]; ++j) {
          const float scale = std::pow(10.0f, float((j + 3 * t) % 10) - 6.0f);
          wide[i].grad.data()[j] = narrow[i].grad.data()[j] =
              scale * std::sin(0.11f * float(j) + float(t + i));
        }
      REQUIRE(set_gemm_kernel(GemmKernel::avx512));
      aw.step(lw);
      REQUIRE(set_gemm_kernel(GemmKernel::avx2));
      an.step(ln);
    }
    REQUIRE(set_gemm_kernel(GemmKernel::automatic));
    for (std::size_t i = 0; i < sizes.size(); ++i) {
      INFO("size " << sizes[i]);
      CHECK(std::memcmp(wide[i].value.data(), narrow[i].value.data(),
                        sizeof(float) * std::size_t(sizes[i])) == 0);
      CHECK(aw.first_moments()[i] == an.first_moments()[i]);
      CHECK(aw.second_moments()[i] == an.second_moments()[i]);
    }
    CHECK(wide.back().value != before);  // the steps moved the weights
  }
}
