#include <catch2/catch.hpp>
#include <cmath>

#include "allocation_counter.hpp"
#include "apes/nn.hpp"

using apes::test::AllocationCount;

TEST_CASE("the allocation counter of the nn tests sees Eigen allocations") {
  long seen = 0;
  {
    AllocationCount count;
    apes::Matrix<float> m(64, 64);
    m.setOnes();
    seen = count();
    CHECK(m.sum() == 4096.0f);
  }
  CHECK(seen >= 1);
}

TEST_CASE("batch-1 tape-free Mlp forward allocates nothing after the first call") {
  apes::Rng rng(1);
  apes::nn::Mlp<float> net({.in = 40, .out = 6}, rng);  // the paper's 512-512 module
  apes::nn::MlpWorkspace<float> ws;
  apes::Matrix<float> x = apes::Matrix<float>::Random(1, 40);
  float checksum = net.forward(x, ws).sum();  // sizes the workspace
  long during = -1;
  {
    AllocationCount count;
    for (int i = 0; i < 100; ++i) {
      x(0, i % 40) += 0.01f;
      checksum += net.forward(x, ws)(0, 0);
    }
    during = count();
  }
  CHECK(during == 0);
  CHECK(std::isfinite(checksum));
}

TEST_CASE("a batched tape-free Mlp forward also reuses its workspace") {
  apes::Rng rng(2);
  apes::nn::Mlp<float> net({.in = 12, .hidden = {64, 64}, .out = 3}, rng);
  apes::nn::MlpWorkspace<float> ws;
  const apes::Matrix<float> x = apes::Matrix<float>::Random(32, 12);
  const apes::Matrix<float> first = net.forward(x, ws);
  long during = -1;
  bool same = true;
  {
    AllocationCount count;
    for (int i = 0; i < 10; ++i) same = same && net.forward(x, ws) == first;
    during = count();
  }
  CHECK(same);
  CHECK(during == 0);
}
