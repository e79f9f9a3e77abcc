// matmul and the allocation-free gemm behind it.
#include <catch2/catch.hpp>

#include "helpers.hpp"

using namespace adtest;
using namespace apes::ad;

namespace {
M op(const M& m, Trans t) { return t == Trans::Yes ? M(m.transpose()) : m; }
}  // namespace

TEST_CASE("gemm matches Eigen's product for every transpose and many shapes") {
  apes::Rng rng(11);
  GemmWorkspace<double> ws;
  // Tiny (coefficient-based), vector-shaped (gemv), medium and large (threaded) products.
  const Index shapes[][3] = {{2, 3, 4},    {1, 7, 30},    {30, 7, 1},    {25, 1, 40},  {17, 33, 9},
                             {64, 64, 64}, {130, 97, 75}, {7, 300, 260}, {300, 5, 260}};
  for (const auto& s : shapes) {
    const Index m = s[0], k = s[1], n = s[2];
    for (Trans ta : {Trans::No, Trans::Yes}) {
      for (Trans tb : {Trans::No, Trans::Yes}) {
        const M a = ta == Trans::No ? random(rng, m, k) : random(rng, k, m);
        const M b = tb == Trans::No ? random(rng, k, n) : random(rng, n, k);
        const M ref = op(a, ta) * op(b, tb);
        M c;
        gemm(c, a, ta, b, tb, 1.0, false, ws);
        INFO("m " << m << " k " << k << " n " << n << " ta " << int(ta) << " tb " << int(tb));
        REQUIRE(c.rows() == m);
        REQUIRE(c.cols() == n);
        CHECK((c - ref).cwiseAbs().maxCoeff() <= 1e-12 * (1 + double(k)));
        // Accumulating form: c += 0.5 op(a) op(b).
        gemm(c, a, ta, b, tb, 0.5, true, ws);
        CHECK((c - 1.5 * ref).cwiseAbs().maxCoeff() <= 1e-12 * (1 + double(k)));
      }
    }
  }
  CHECK(ws.bytes() > 0);
}

TEST_CASE("gemm in float agrees with Eigen on a layer-sized product") {
  apes::Rng rng(12);
  apes::MatrixR a = random(rng, 256, 120).cast<float>(), b = random(rng, 120, 512).cast<float>();
  apes::MatrixR c, ref = a * b;
  GemmWorkspace<float> ws;
  gemm(c, a, Trans::No, b, Trans::No, 1.0f, false, ws);
  CHECK((c - ref).cwiseAbs().maxCoeff() < 1e-4f);
  gemm(c, b, Trans::Yes, a, Trans::Yes, 1.0f, false, ws);  // (a b)^T
  CHECK((c - ref.transpose()).cwiseAbs().maxCoeff() < 1e-4f);
}

TEST_CASE("gemm's bits depend on the shape alone: not on the threads, nor on the CPU's caches") {
  // Eigen sizes its own product's blocks from the cache sizes it reads from the CPU; gemm's blocks
  // are a function of the shape, and its split into one panel per thread changes no bits.
  const int threads = Eigen::nbThreads();
  const std::ptrdiff_t l1 = Eigen::l1CacheSize(), l2 = Eigen::l2CacheSize(),
                       l3 = Eigen::l3CacheSize();
  apes::Rng rng(17);
  struct Setting {
    int threads;
    std::ptrdiff_t l1, l2, l3;
  };
  const Setting settings[] = {{1, 16 << 10, 256 << 10, 4 << 20},
                              {2, 64 << 10, 2 << 20, 64 << 20},
                              {2, 32 << 10, 512 << 10, 8 << 20}};
  bool eigen_changed = false;
  for (Index m : {30, 128, 257, 3840}) {
    for (Index k : {40, 200, 1000}) {
      // n = 96 splits C's rows over two threads (when m >= 96), n = 301 its columns.
      const Index n = m >= 257 ? 96 : 301;
      const apes::MatrixR a = random(rng, m, k).cast<float>(), b = random(rng, k, n).cast<float>();
      const apes::MatrixR at = a.transpose();
      apes::MatrixR ref, ref_t, c, eigen_ref, eigen_c;
      {
        GemmWorkspace<float> ws;
        Eigen::setNbThreads(1);
        Eigen::setCpuCacheSizes(l1, l2, l3);
        gemm(ref, a, Trans::No, b, Trans::No, 1.0f, false, ws);
        gemm(ref_t, at, Trans::Yes, b, Trans::No, 1.0f, false, ws);
        eigen_ref.noalias() = a * b;
      }
      for (const Setting& st : settings) {
        GemmWorkspace<float> ws;
        Eigen::setNbThreads(st.threads);
        Eigen::setCpuCacheSizes(st.l1, st.l2, st.l3);
        INFO("m " << m << " k " << k << " threads " << st.threads << " L1 " << st.l1);
        gemm(c, a, Trans::No, b, Trans::No, 1.0f, false, ws);
        CHECK(c == ref);
        gemm(c, at, Trans::Yes, b, Trans::No, 1.0f, false, ws);
        CHECK(c == ref_t);
        eigen_c.noalias() = a * b;
        eigen_changed = eigen_changed || eigen_c != eigen_ref;
      }
    }
  }
  // The settings are ones that do change the bits of Eigen's own product.
  CHECK(eigen_changed);
  Eigen::setCpuCacheSizes(l1, l2, l3);
  Eigen::setNbThreads(threads);
}

TEST_CASE("matmul gradients match finite differences for every transpose combination") {
  apes::Rng rng(13);
  for (Trans ta : {Trans::No, Trans::Yes}) {
    for (Trans tb : {Trans::No, Trans::Yes}) {
      M a = ta == Trans::No ? random(rng, 5, 4) : random(rng, 4, 5);
      M b = tb == Trans::No ? random(rng, 4, 6) : random(rng, 6, 4);
      const M w = random(rng, 5, 6);
      INFO("ta " << int(ta) << " tb " << int(tb));
      CHECK(check([&](T& t, Leaves v) { return sum(matmul(v[0], v[1], ta, tb) * t.constant(w)); },
                  {&a, &b}) < kTol);
    }
  }
}

TEST_CASE("matmul gradients are right for products large enough to use the blocked kernel") {
  apes::Rng rng(14);
  // 24 x 20 x 18: past the coefficient-based threshold, so gemm's packed path runs both ways.
  M a = random(rng, 20, 24), b = random(rng, 18, 20);
  const M w = random(rng, 24, 18);
  CHECK(check(
            [&](T& t, Leaves v) {
              return sum(matmul(v[0], v[1], Trans::Yes, Trans::Yes) * t.constant(w));
            },
            {&a, &b}) < kTol);
  M x = random(rng, 30, 16), y = random(rng, 16, 1);  // matrix-vector
  CHECK(check([&](T&, Leaves v) { return sum(square(matmul(v[0], v[1]))); }, {&x, &y}) < kTol);
}

TEST_CASE("matmul of an operand with itself accumulates both gradients") {
  apes::Rng rng(15);
  M a = random(rng, 4, 4);
  CHECK(check([&](T&, Leaves v) { return sum(matmul(v[0], v[0], Trans::No, Trans::Yes)); }, {&a}) <
        kTol);
}

TEST_CASE("matmul with a constant operand computes only the needed gradient") {
  apes::Rng rng(16);
  M w = random(rng, 3, 2), g;
  const M x = random(rng, 4, 3);
  T t;
  const V xc = t.constant(x);
  t.backward(sum(matmul(xc, t.leaf(w, g))));
  CHECK(g.isApprox(x.transpose() * M::Ones(4, 2)));
  CHECK(xc.grad().isZero(0));
}

TEST_CASE("matmul with mismatched inner dimensions names the op and both shapes") {
  T t;
  const V a = t.constant(M::Ones(3, 4));
  const V b = t.constant(M::Ones(5, 2));
  CHECK_THROWS_AS(matmul(a, b), apes::Error);
  CHECK_THROWS_WITH(matmul(a, b),
                    Catch::Contains("matmul") && Catch::Contains("3x4") && Catch::Contains("5x2"));
  CHECK_THROWS_WITH(matmul(a, b, Trans::Yes, Trans::No),
                    Catch::Contains("a^T is 4x3") && Catch::Contains("5x2"));
  CHECK_NOTHROW(matmul(a, t.constant(M::Ones(2, 4)), Trans::No, Trans::Yes));
}
