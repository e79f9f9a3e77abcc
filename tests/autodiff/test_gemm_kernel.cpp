// apes's own product kernel (autodiff/gemm_kernel.hpp) against Eigen's, bit for bit.
#include <catch2/catch.hpp>

#include <cstring>
#include <limits>
#include <vector>

#include "apes/autodiff/gemm.hpp"
#include "helpers.hpp"

using namespace adtest;
using namespace apes::ad;
using apes::Index;
using apes::MatrixR;

namespace {

// Values of several magnitudes, so that two orders of the same sum rarely round alike.
MatrixR spread(apes::Rng& rng, Index rows, Index cols) {
  MatrixR m = random(rng, rows, cols).cast<float>();
  for (Index i = 0; i < m.size(); ++i) m.data()[i] *= float(1 << (i * 7 % 11));
  return m;
}

bool same_bits(const MatrixR& x, const MatrixR& y) {
  return x.rows() == y.rows() && x.cols() == y.cols() &&
         std::memcmp(x.data(), y.data(), std::size_t(x.size()) * sizeof(float)) == 0;
}

std::vector<GemmKernel> own_kernels() {
  std::vector<GemmKernel> k;
  for (GemmKernel g : {GemmKernel::avx2, GemmKernel::avx512})
    if (detail::gemm_kernel_available(g)) k.push_back(g);
  return k;
}

struct KernelGuard {
  GemmKernel before = detail::gemm_kernel_setting().load();
  ~KernelGuard() { detail::gemm_kernel_setting().store(before); }
};

}  // namespace

TEST_CASE("the plain-order columns are Eigen's 3- and 2-packet register blocks of each mc block") {
  CHECK(detail::column_paths(128, 128).plain == 120);
  CHECK(detail::column_paths(136, 144).plain == 136);  // 5 x 24 + 16
  CHECK(detail::column_paths(10, 24).plain == 0);
  CHECK(detail::column_paths(40, 48).plain == 40);
  CHECK(detail::column_paths(47, 48).plain == 40);
  CHECK(detail::column_paths(700, 672).plain == 672 + 24);  // last block of 28: 24 plain
  const auto p = detail::column_paths(20, 24);  // 16 plain, then 4 in the half-packet path
  CHECK(p.plain == 16);
  CHECK(p.one_packet == 16);
  CHECK(p.split == 20);
  const auto q = detail::column_paths(11, 24);  // 8 in the 1-packet path, 3 scalar
  CHECK(q.plain == 0);
  CHECK(q.one_packet == 8);
  CHECK(q.split == 8);
}

TEST_CASE("apes's kernel gives Eigen's bits for every shape, alpha and transpose") {
  const auto kernels = own_kernels();
#ifdef APES_AD_OWN_GEMM
  REQUIRE(!kernels.empty());
#endif
  KernelGuard guard;
  apes::Rng rng(23);
  // The layers' shapes (rows x depth x features), random ones, depths past one kc block (288)
  // and feature counts past one mc block.
  std::vector<std::array<Index, 3>> shapes = {
      {976, 128, 128}, {496, 128, 128}, {976, 2, 128},  {976, 404, 128}, {3840, 512, 512},
      {128, 300, 40},  {33, 45, 10},    {5, 600, 700},  {7, 130, 1400},  {1, 50, 64},
      {30, 20, 17},    {4, 8, 8},       {99, 333, 264}, {100, 1, 64},  {100, 4, 64},
      {7, 3, 5},       {61, 7, 130}};
  for (int i = 0; i < 40; ++i)
    shapes.push_back({1 + Index(rng.below(700)), 1 + Index(rng.below(700)),
                      1 + Index(rng.below(300))});
  for (const auto& s : shapes) {
    const Index m = s[0], k = s[1], n = s[2];
    const MatrixR a = spread(rng, m, k), b = spread(rng, k, n), c0 = spread(rng, m, n);
    const MatrixR at = a.transpose(), bt = b.transpose();
    for (float alpha : {1.0f, 0.75f}) {
      // op(A) op(B) for the four transposes: A stored m x k or k x m, B k x n or n x k.
      auto panel = [&](auto ta, auto tb, MatrixR& out, bool eigen,
                       detail::PersistentBlocking<float>& blocking) {
        constexpr Trans TA = decltype(ta)::value, TB = decltype(tb)::value;
        const float* ap = TA == Trans::No ? a.data() : at.data();
        const float* bp = TB == Trans::No ? b.data() : bt.data();
        const Index lda = TA == Trans::No ? k : m, ldb = TB == Trans::No ? n : k;
        if (eigen)
          detail::eigen_gemm_panel<float, TA, TB>(m, n, k, ap, lda, bp, ldb, out.data(), n, alpha,
                                                  blocking);
        else
          detail::gemm_panel<float, TA, TB>(m, n, k, ap, lda, bp, ldb, out.data(), n, alpha,
                                            blocking);
      };
      using No = std::integral_constant<Trans, Trans::No>;
      using Yes = std::integral_constant<Trans, Trans::Yes>;
      auto each = [&](auto f) {
        f(No{}, No{});
        f(Yes{}, No{});
        f(No{}, Yes{});
        f(Yes{}, Yes{});
      };
      each([&](auto ta, auto tb) {
        detail::PersistentBlocking<float> blocking;
        MatrixR ref = c0;
        panel(ta, tb, ref, true, blocking);
        for (GemmKernel g : kernels) {
          REQUIRE(set_gemm_kernel(g));
          MatrixR c = c0;
          panel(ta, tb, c, false, blocking);
          INFO("m " << m << " k " << k << " n " << n << " alpha " << alpha << " kernel "
                    << gemm_kernel_name(g) << " ta " << int(decltype(ta)::value) << " tb "
                    << int(decltype(tb)::value));
          CHECK(same_bits(c, ref));
        }
      });
    }
  }
  // The whole product through gemm: C = op(A) op(B) reads nothing of C's old values (NaN here),
  // over one and several depth blocks and for every transpose.
  for (GemmKernel g : kernels) {
    for (const auto& s : std::vector<std::array<Index, 3>>{{976, 128, 128}, {300, 400, 130}}) {
      const Index m = s[0], k = s[1], n = s[2];
      const MatrixR a = spread(rng, m, k), b = spread(rng, k, n);
      const MatrixR at = a.transpose(), bt = b.transpose();
      for (int t = 0; t < 4; ++t) {
        const Trans ta = t & 1 ? Trans::Yes : Trans::No, tb = t & 2 ? Trans::Yes : Trans::No;
        const MatrixR& ao = ta == Trans::No ? a : at;
        const MatrixR& bo = tb == Trans::No ? b : bt;
        GemmWorkspace<float> ws;
        MatrixR ref;
        REQUIRE(set_gemm_kernel(GemmKernel::eigen));
        gemm(ref, ao, ta, bo, tb, 1.0f, false, ws);
        REQUIRE(set_gemm_kernel(g));
        MatrixR c = MatrixR::Constant(m, n, std::numeric_limits<float>::quiet_NaN());
        gemm(c, ao, ta, bo, tb, 1.0f, false, ws);
        INFO("m " << m << " k " << k << " n " << n << " t " << t << " kernel "
                  << gemm_kernel_name(g));
        CHECK(same_bits(c, ref));
      }
    }
  }
}

TEST_CASE("the kernel choice refuses what the build or CPU cannot run") {
  KernelGuard guard;
  CHECK(set_gemm_kernel(GemmKernel::eigen));
  CHECK(gemm_kernel() == GemmKernel::eigen);
  CHECK(set_gemm_kernel(GemmKernel::avx512) == detail::gemm_kernel_available(GemmKernel::avx512));
  CHECK(set_gemm_kernel(GemmKernel::automatic));
  CHECK(gemm_kernel() != GemmKernel::automatic);
}
