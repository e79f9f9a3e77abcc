// matmul and the allocation-free gemm behind it.
#include <array>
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

// A fused layer op against its reference, bit for bit: values and the gradients of x, w and b.
// Rows x inputs x outputs: a batch, one row (b and the product the same shape), one output (b a
// scalar broadcast), and sizes large enough for the blocked kernel. The layer is applied twice on
// one tape (its gradients accumulate) and its first output used twice, in a loss that is not
// linear in the output. Returns how many outputs were exactly 0 over all shapes.
template <class Fused, class Reference>
Index check_same_layer(apes::Rng& rng, Fused fused, Reference reference) {
  Index zeros = 0;
  for (auto [n, in, out] : {std::array<Index, 3>{7, 5, 3}, {1, 5, 3}, {7, 5, 1}, {40, 33, 20}}) {
    INFO("n " << n << " in " << in << " out " << out);
    const M x1 = random(rng, n, in), x2 = random(rng, n, in), w = random(rng, in, out),
            b = random(rng, 1, out), c = random(rng, n, out);
    auto run = [&](auto layer, M& gx, M& gw, M& gb) {
      M wv = w, bv = b, xv = x1;
      T t;
      const V wl = t.leaf(wv, gw), bl = t.leaf(bv, gb), xl = t.leaf(xv, gx);
      const V y1 = layer(xl, wl, bl), y2 = layer(t.constant(x2), wl, bl);
      t.backward(sum(square(y1) * t.constant(c)) + sum(y2 * y1));
      return M(y1.value());
    };
    M gx_a, gw_a, gb_a, gx_b, gw_b, gb_b;
    const M y_a = run(fused, gx_a, gw_a, gb_a), y_b = run(reference, gx_b, gw_b, gb_b);
    CHECK((y_a.array() == y_b.array()).all());
    CHECK((gx_a.array() == gx_b.array()).all());
    CHECK((gw_a.array() == gw_b.array()).all());
    CHECK((gb_a.array() == gb_b.array()).all());
    zeros += (y_a.array() == 0).count();
  }
  return zeros;
}

TEST_CASE("affine(x, w, b) is matmul(x, w) + b bit for bit, forward and backward") {
  apes::Rng rng(17);
  check_same_layer(
      rng, [](V x, V w, V b) { return affine(x, w, b); },
      [](V x, V w, V b) { return matmul(x, w) + b; });
  apes::Rng r2(18);
  M a = random(r2, 6, 4), w = random(r2, 4, 3), b = random(r2, 1, 3);
  CHECK(check([&](T&, Leaves v) { return sum(square(affine(v[0], v[1], v[2]))); }, {&a, &w, &b}) <
        kTol);
}

TEST_CASE("affine_relu(x, w, b) is relu(affine(x, w, b)) bit for bit, forward and backward") {
  apes::Rng rng(19);
  const Index zeros = check_same_layer(
      rng, [](V x, V w, V b) { return affine_relu(x, w, b); },
      [](V x, V w, V b) { return relu(affine(x, w, b)); });
  CHECK(zeros > 20);  // many units are off, so the ReLU's gradient mask is exercised
  apes::Rng r2(20);
  M a = random(r2, 6, 4), w = random(r2, 4, 3), b = random(r2, 1, 3);
  CHECK(check([&](T&, Leaves v) { return sum(square(affine_relu(v[0], v[1], v[2]))); },
              {&a, &w, &b}) < kTol);
}

TEST_CASE("affine with mismatched shapes names the op and the shapes") {
  T t;
  const V x = t.constant(M::Ones(3, 4)), w = t.constant(M::Ones(4, 2));
  CHECK_THROWS_WITH(affine(x, t.constant(M::Ones(5, 2)), t.constant(M::Ones(1, 2))),
                    Catch::Contains("affine") && Catch::Contains("3x4") && Catch::Contains("5x2"));
  CHECK_THROWS_WITH(affine(x, w, t.constant(M::Ones(2, 2))),
                    Catch::Contains("b must be 1 x 2") && Catch::Contains("2x2"));
  CHECK_NOTHROW(affine(x, w, t.constant(M::Ones(1, 2))));
  CHECK_THROWS_WITH(
      affine_relu(x, t.constant(M::Ones(5, 2)), t.constant(M::Ones(1, 2))),
      Catch::Contains("affine_relu") && Catch::Contains("3x4") && Catch::Contains("5x2"));
}
