#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "../nn/allocation_counter.hpp"
#include "apes/dist.hpp"

using apes::Matrix;
using apes::test::AllocationCount;

TEST_CASE("the allocation counter of the dist tests sees Eigen allocations") {
  long seen = 0;
  {
    AllocationCount count;
    Matrix<float> m(32, 32);
    m.setZero();
    seen = count();
    CHECK(m.sum() == 0.0f);
  }
  CHECK(seen >= 1);
}

TEST_CASE("batch-1 tape-free sampling and log-densities allocate nothing") {
  apes::Rng rng(1);
  const apes::Tanh dist{.log_std_max = -3};
  const Matrix<float> mean = Matrix<float>::Random(1, 3),
                      log_std = Matrix<float>::Constant(1, 3, -1);
  Matrix<float> u(1, 3), a(1, 3);
  const Matrix<float> logits = Matrix<float>::Random(1, 10);
  const std::vector<Matrix<float>> means(10, mean), log_stds(10, log_std);
  float lp = 0, mix = 0;
  apes::Index z = -1;
  long allocations = -1;
  {
    AllocationCount count;
    for (int i = 0; i < 50; ++i) {
      z = apes::Categorical<10>::sample(logits, 0, rng);
      dist.sample(mean, log_std, rng, u, a);
      lp += dist.log_prob_row(mean, log_std, u, 0);
      mix += apes::mixture_log_prob_row<float>(dist, logits, means, log_stds, u, 0);
    }
    allocations = count();
  }
  CHECK(allocations == 0);
  CHECK(z >= 0);
  CHECK(z < 10);
  CHECK(std::isfinite(lp));
  CHECK(mix == Approx(lp).epsilon(1e-4));  // identical components: the mixture is one component
}
