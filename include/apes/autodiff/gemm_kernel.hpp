// apes's own register kernel for C += alpha A B in float with row-major A, B and C (the forward
// product of every layer), with an AVX-512 variant chosen at run time that gives the same bits.
//
// Why: a product's bits must not depend on the CPU (docs/reproduce.md, "Same seed, another
// CPU"), so the portable build runs Eigen's AVX2 kernel even on CPUs with AVX-512, at half their
// width. Eigen's AVX-512 kernel would give other bits: its register blocks, its leftover paths
// and its depth blocking follow the packet width.
//
// What makes the bits equal: Eigen computes a row-major product as its transpose, so its kernel's
// "rows" are the columns of C (a layer's output features) and its register blocks run along
// them: 3 or 2 packets of 8 floats (AVX2) at a time, over the depth in blocks of kc (the
// blocking of gemm.hpp, a function of the shape). In those blocks every element of C is summed
// in plain order: acc = 0, acc = fma(B(k, j), A(i, k), acc) for k = k0 .. k0 + kc - 1, then
// C(i, j) = fma(acc, alpha, C(i, j)), one depth block after the other. Only the last few columns
// of a block of mc columns (fewer than 16: the 1-packet, half-packet and scalar paths) are summed
// in another order (two or four interleaved partial sums). This kernel computes the columns that
// Eigen sums in plain order, in that order, with 8 lanes (AVX2) or 16 (AVX-512); each lane is one
// element of C, so the vector width changes which elements are computed together, never how one
// is summed. The few columns left go to Eigen's kernel as a product of their own, where they take
// the same paths as in the whole product (gemm.hpp, gemm_panel; tests/autodiff/test_gemm_kernel.cpp
// compares every kernel with Eigen's, bit for bit, over random shapes and both blockings).
//
// The kernel needs no packing: a block of B's columns (24 or 64 floats wide, kc deep) stays in
// L1 while every row of A passes over it.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <string_view>
#include <type_traits>

#include "apes/core/types.hpp"

#if defined(__x86_64__) && defined(__AVX2__) && defined(__FMA__) && \
    (defined(__GNUC__) || defined(__clang__)) && !defined(EIGEN_DONT_VECTORIZE)
#include <immintrin.h>
#define APES_AD_OWN_GEMM 1
// Everything between APES_AVX512_BEGIN and APES_AVX512_END is compiled for AVX-512F, whatever
// the build's -march; it runs only where cpu_has_avx512f() (the kernels here, nn::Adam's floats).
#if defined(__clang__)
#define APES_AVX512_BEGIN \
  _Pragma("clang attribute push(__attribute__((target(\"avx512f\"))), apply_to = function)")
#define APES_AVX512_END _Pragma("clang attribute pop")
#else
#define APES_AVX512_BEGIN _Pragma("GCC push_options") _Pragma("GCC target(\"avx512f\")")
#define APES_AVX512_END _Pragma("GCC pop_options")
#endif
#if defined(__clang__)
#define APES_UNROLL _Pragma("unroll")
#else
#define APES_UNROLL _Pragma("GCC unroll 16")
#endif
#endif

namespace apes::ad {

/// Which register kernel runs the forward products (float, row-major, C += alpha A B).
/// `automatic`: AVX-512 where the CPU has it, else AVX2; `eigen`: Eigen's kernel throughout (the
/// products before apes had its own); all give the same bits. The environment variable
/// APES_GEMM_KERNEL (eigen, avx2, avx512) sets the choice at start-up, for benchmarks.
enum class GemmKernel { automatic, eigen, avx2, avx512 };

namespace detail {

inline bool cpu_has_avx512f() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  static const bool has = __builtin_cpu_supports("avx512f");
  return has;
#else
  return false;
#endif
}

/// The kernels this build and this CPU can run.
inline bool gemm_kernel_available(GemmKernel k) {
  switch (k) {
    case GemmKernel::automatic:
    case GemmKernel::eigen:
      return true;
#ifdef APES_AD_OWN_GEMM
    case GemmKernel::avx2:
      return true;
    case GemmKernel::avx512:
      return cpu_has_avx512f();
#else
    default:
      return false;
#endif
  }
  return false;
}

inline GemmKernel gemm_kernel_from_environment() {
  const char* v = std::getenv("APES_GEMM_KERNEL");
  if (v == nullptr) return GemmKernel::automatic;
  const std::string_view s(v);
  GemmKernel k = GemmKernel::automatic;
  if (s == "eigen") k = GemmKernel::eigen;
  if (s == "avx2") k = GemmKernel::avx2;
  if (s == "avx512") k = GemmKernel::avx512;
  return gemm_kernel_available(k) ? k : GemmKernel::automatic;
}

inline std::atomic<GemmKernel>& gemm_kernel_setting() {
  static std::atomic<GemmKernel> k{gemm_kernel_from_environment()};
  return k;
}

}  // namespace detail

/// Chooses the kernel of the forward products; false (and no change) if this build or CPU lacks
/// it. Not to be called while another thread runs a product.
inline bool set_gemm_kernel(GemmKernel k) {
  if (!detail::gemm_kernel_available(k)) return false;
  detail::gemm_kernel_setting().store(k, std::memory_order_relaxed);
  return true;
}

/// The kernel the forward products use (`automatic` resolved).
inline GemmKernel gemm_kernel() {
  const GemmKernel k = detail::gemm_kernel_setting().load(std::memory_order_relaxed);
  if (k != GemmKernel::automatic) return k;
#ifdef APES_AD_OWN_GEMM
  return detail::cpu_has_avx512f() ? GemmKernel::avx512 : GemmKernel::avx2;
#else
  return GemmKernel::eigen;
#endif
}

inline const char* gemm_kernel_name(GemmKernel k) {
  switch (k) {
    case GemmKernel::automatic: return "automatic";
    case GemmKernel::eigen: return "eigen";
    case GemmKernel::avx2: return "avx2";
    case GemmKernel::avx512: return "avx512";
  }
  return "?";
}

namespace detail {

/// The columns of a row-major product C (Eigen's kernel's rows, in blocks of mc) by the order
/// in which Eigen's AVX2 kernel sums them: [0, plain) in plain order (every block of mc, a
/// multiple of 24, whole, and of the last block its 3-packet (24) and 2-packet (16) register
/// blocks), [plain, split) in its 1-packet (8) and half-packet (4) paths, the rest (fewer than 4)
/// in its scalar path.
struct ColumnPaths {
  Index plain = 0, one_packet = 0, split = 0;  // one_packet: where the half-packet path starts
};
inline ColumnPaths column_paths(Index n, Index mc) {
  ColumnPaths p;
  if (mc <= 0 || n <= 0) return p;
  const Index last_start = (n - 1) / mc * mc;
  Index left = n - last_start;
  p.plain = last_start + left / 24 * 24 + left % 24 / 16 * 16;
  left = n - p.plain;
  p.one_packet = p.plain + left / 8 * 8;
  p.split = p.one_packet + (n - p.one_packet) / 4 * 4;
  return p;
}

#ifdef APES_AD_OWN_GEMM

/// A(i, k) at a[i * ra + k * ka]: (lda, 1) for A as stored, (1, lda) for A transposed.
struct AStride {
  Index row, depth;
};

/// One packet of 8 (AVX) or 4 (SSE, with FMA) floats: Eigen's Packet8f and Packet4f.
struct Lanes8 {
  using T = __m256;
  static constexpr Index width = 8;
  static T zero() { return _mm256_setzero_ps(); }
  static T load(const float* p) { return _mm256_loadu_ps(p); }
  static T set1(float x) { return _mm256_set1_ps(x); }
  static T fma(T a, T b, T c) { return _mm256_fmadd_ps(a, b, c); }
  static T add(T a, T b) { return _mm256_add_ps(a, b); }
  static T mul(T a, T b) { return _mm256_mul_ps(a, b); }
  static T sub(T a, T b) { return _mm256_sub_ps(a, b); }
  static T div(T a, T b) { return _mm256_div_ps(a, b); }
  static T sqrt(T a) { return _mm256_sqrt_ps(a); }
  static void store(float* p, T x) { _mm256_storeu_ps(p, x); }
};
struct Lanes4 {
  using T = __m128;
  static T zero() { return _mm_setzero_ps(); }
  static T load(const float* p) { return _mm_loadu_ps(p); }
  static T set1(float x) { return _mm_set1_ps(x); }
  static T fma(T a, T b, T c) { return _mm_fmadd_ps(a, b, c); }
  static T add(T a, T b) { return _mm_add_ps(a, b); }
  static void store(float* p, T x) { _mm_storeu_ps(p, x); }
};

/// Eigen's 1-packet and half-packet paths (GeneralBlockPanelKernel.h, lhs_process_one_packet):
/// one packet of columns by R rows. With Split (rows in Eigen's groups of 4), the even and the
/// odd steps of the depth's first kn & ~7 are summed apart and added, then the rest of the depth
/// follows in order; without (the last rows, m mod 4), plain order.
template <bool Split, int R, class L>
void narrow_tile(Index kn, const float* a, AStride sa, const float* b, Index ldb, float* c,
                 Index ldc, float alpha, bool load_c) {
  using T = typename L::T;
  T even[R], odd[R];
  APES_UNROLL
  for (int r = 0; r < R; ++r) even[r] = odd[r] = L::zero();
  Index k = 0;
  if constexpr (Split) {
    const Index peeled = kn & ~Index(7);
    for (; k < peeled; k += 2) {
      const T w0 = L::load(b + k * ldb), w1 = L::load(b + (k + 1) * ldb);
      APES_UNROLL
      for (int r = 0; r < R; ++r) {
        even[r] = L::fma(w0, L::set1(a[r * sa.row + k * sa.depth]), even[r]);
        odd[r] = L::fma(w1, L::set1(a[r * sa.row + (k + 1) * sa.depth]), odd[r]);
      }
    }
    APES_UNROLL
    for (int r = 0; r < R; ++r) even[r] = L::add(even[r], odd[r]);
  }
  for (; k < kn; ++k) {
    const T w = L::load(b + k * ldb);
    APES_UNROLL
    for (int r = 0; r < R; ++r) even[r] = L::fma(w, L::set1(a[r * sa.row + k * sa.depth]), even[r]);
  }
  const T al = L::set1(alpha);
  APES_UNROLL
  for (int r = 0; r < R; ++r) {
    float* p = c + r * ldc;
    L::store(p, L::fma(even[r], al, load_c ? L::load(p) : L::zero()));
  }
}

/// t(kk, j) = b[j * ldb + kk] for j < w, kk < k (t row-major, w wide): a transposed B copied to
/// the stored form the kernel reads, in 8 x 8 blocks through AVX registers (a copy: no bits).
inline void transpose_into(const float* b, Index ldb, Index w, Index k, float* t) {
  Index j = 0;
  for (; j + 8 <= w; j += 8) {
    Index kk = 0;
    for (; kk + 8 <= k; kk += 8) {
      __m256 r[8];
      APES_UNROLL
      for (int i = 0; i < 8; ++i) r[i] = _mm256_loadu_ps(b + (j + i) * ldb + kk);
      // Pairs, then quads, then the 128-bit halves: row i of the result is column i of r.
      __m256 u[8], v[8];
      APES_UNROLL
      for (int i = 0; i < 8; i += 2) {
        u[i] = _mm256_unpacklo_ps(r[i], r[i + 1]);
        u[i + 1] = _mm256_unpackhi_ps(r[i], r[i + 1]);
      }
      APES_UNROLL
      for (int i = 0; i < 8; i += 4) {
        v[i] = _mm256_shuffle_ps(u[i], u[i + 2], _MM_SHUFFLE(1, 0, 1, 0));
        v[i + 1] = _mm256_shuffle_ps(u[i], u[i + 2], _MM_SHUFFLE(3, 2, 3, 2));
        v[i + 2] = _mm256_shuffle_ps(u[i + 1], u[i + 3], _MM_SHUFFLE(1, 0, 1, 0));
        v[i + 3] = _mm256_shuffle_ps(u[i + 1], u[i + 3], _MM_SHUFFLE(3, 2, 3, 2));
      }
      APES_UNROLL
      for (int i = 0; i < 4; ++i) {
        _mm256_storeu_ps(t + (kk + i) * w + j, _mm256_permute2f128_ps(v[i], v[i + 4], 0x20));
        _mm256_storeu_ps(t + (kk + i + 4) * w + j, _mm256_permute2f128_ps(v[i], v[i + 4], 0x31));
      }
    }
    for (; kk < k; ++kk)
      for (Index i = 0; i < 8; ++i) t[kk * w + j + i] = b[(j + i) * ldb + kk];
  }
  for (; j < w; ++j)
    for (Index kk = 0; kk < k; ++kk) t[kk * w + j] = b[j * ldb + kk];
}

/// Register blocks: AVX2 4 rows x 3 packets (12 accumulators of 16 registers, Eigen's own
/// 24 x 4), AVX-512 6 rows x 4 packets (24 of 32).
inline constexpr int kAvx2Rows = 4, kAvx2Packets = 3, kAvx512Rows = 6, kAvx512Packets = 4;

// The tile, once per instruction set (gemm_tile-inl.hpp).
namespace avx2 {
struct Lanes : Lanes8 {
  struct Mask {};  // every packet is whole
  static constexpr Index width = 8;
  static constexpr int rows = kAvx2Rows;
  static T load_last(Mask, const float* p) { return load(p); }
  static void store_last(Mask, float* p, T x) { store(p, x); }
};
#include "apes/autodiff/gemm_tile-inl.hpp"
}  // namespace avx2

APES_AVX512_BEGIN
namespace avx512 {
struct Lanes {
  using T = __m512;
  using Mask = __mmask16;  // the columns of the last packet
  static constexpr Index width = 16;
  static constexpr int rows = kAvx512Rows;
  static T zero() { return _mm512_setzero_ps(); }
  static T load(const float* p) { return _mm512_loadu_ps(p); }
  static T load_last(Mask m, const float* p) { return _mm512_maskz_loadu_ps(m, p); }
  static T set1(float x) { return _mm512_set1_ps(x); }
  static T fma(T a, T b, T c) { return _mm512_fmadd_ps(a, b, c); }
  static T mul(T a, T b) { return _mm512_mul_ps(a, b); }
  static T sub(T a, T b) { return _mm512_sub_ps(a, b); }
  static T div(T a, T b) { return _mm512_div_ps(a, b); }
  static T sqrt(T a) { return _mm512_sqrt_ps(a); }
  static void store(float* p, T x) { _mm512_storeu_ps(p, x); }
  static void store_last(Mask m, float* p, T x) { _mm512_mask_storeu_ps(p, m, x); }
};
#include "apes/autodiff/gemm_tile-inl.hpp"

/// Eigen's 1-packet path for R rows in its groups of 4 (narrow_tile<true, 4, Lanes8>'s sums) of
/// A as stored, where A(i, k) and A(i, k + 1) are adjacent, at twice the width: one register holds
/// a row's even and odd partial sums side by side (lane 2j the even depth steps of column j, lane
/// 2j + 1 its odd ones), multiplied by B's depth steps interleaved the same way (for even k,
/// B(k, j) at bp[8k + 2j] and B(k + 1, j) beside it) and by A(i, k), A(i, k + 1) broadcast as a
/// pair.
/// Every lane sums what narrow_tile's lane j of `even` or of `odd` sums, in the same order; the
/// two are added (even + odd), then the rest of the depth follows in plain order at 8 lanes.
template <int R>
void paired_tile(Index kn, Index peeled, const float* a, Index lda, const float* bp,
                 const float* b, Index ldb, float* c, Index ldc, float alpha, bool load_c) {
  __m512 acc[R];
  APES_UNROLL
  for (int r = 0; r < R; ++r) acc[r] = _mm512_setzero_ps();
  for (Index k = 0; k < peeled; k += 2) {
    const __m512 w = _mm512_load_ps(bp + 8 * k);
    APES_UNROLL
    for (int r = 0; r < R; ++r) {
      double pair;  // A(i, k) and A(i, k + 1)
      std::memcpy(&pair, a + r * lda + k, sizeof pair);
      acc[r] = _mm512_fmadd_ps(w, _mm512_castpd_ps(_mm512_set1_pd(pair)), acc[r]);
    }
  }
  const __m512i evens = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 0, 0, 0, 0, 0, 0, 0, 0);
  const __m512i odds = _mm512_setr_epi32(1, 3, 5, 7, 9, 11, 13, 15, 0, 0, 0, 0, 0, 0, 0, 0);
  const __m256 al = Lanes8::set1(alpha);
  APES_UNROLL
  for (int r = 0; r < R; ++r) {
    __m256 s = _mm512_castps512_ps256(_mm512_add_ps(_mm512_permutexvar_ps(evens, acc[r]),
                                                    _mm512_permutexvar_ps(odds, acc[r])));
    for (Index k = peeled; k < kn; ++k)
      s = Lanes8::fma(Lanes8::load(b + k * ldb), Lanes8::set1(a[r * lda + k]), s);
    float* p = c + r * ldc;
    Lanes8::store(p, Lanes8::fma(s, al, load_c ? Lanes8::load(p) : Lanes8::zero()));
  }
}

/// The rows of narrow_columns<Lanes8> that Eigen splits (its groups of 4), of A as stored, by
/// paired_tile: 8 rows at a time, then a last group of 4. Returns the number of rows done (m
/// rounded down to 4), or 0 when the depth block is too deep for the interleaved copy of B.
inline Index paired_rows(Index m, Index kn, const float* a, Index lda, const float* b, Index ldb,
                         float* c, Index ldc, float alpha, bool load_c) {
  constexpr Index kMaxPeeled = 512;  // a depth block is at most kc (gemm.hpp: 288 floats)
  const Index peeled = kn & ~Index(7);
  if (peeled > kMaxPeeled) return 0;
  alignas(64) float bp[8 * kMaxPeeled];
  for (Index k = 0; k < peeled; k += 2)
    for (Index j = 0; j < 8; ++j) {
      bp[8 * k + 2 * j] = b[k * ldb + j];
      bp[8 * k + 2 * j + 1] = b[(k + 1) * ldb + j];
    }
  const Index groups = m / 4 * 4;
  Index i0 = 0;
  for (; i0 + 8 <= groups; i0 += 8)
    paired_tile<8>(kn, peeled, a + i0 * lda, lda, bp, b, ldb, c + i0 * ldc, ldc, alpha, load_c);
  if (i0 < groups)
    paired_tile<4>(kn, peeled, a + i0 * lda, lda, bp, b, ldb, c + i0 * ldc, ldc, alpha, load_c);
  return groups;
}
}  // namespace avx512
APES_AVX512_END

/// Columns [j0, j0 + width of L) of C, every row, by Eigen's 1-packet or half-packet path.
/// With `paired` (the AVX-512 kernel, 8-lane packets, A as stored) the split rows go to
/// avx512::paired_rows, which gives the same bits at twice the width.
template <class L>
void narrow_columns(Index m, Index kn, const float* a, AStride sa, const float* b, Index ldb,
                    float* c, Index ldc, float alpha, bool load_c, bool paired = false) {
  const Index groups = m / 4 * 4;
  Index i0 = 0;
  if constexpr (std::is_same_v<L, Lanes8>)
    if (paired && sa.depth == 1)
      i0 = avx512::paired_rows(m, kn, a, sa.row, b, ldb, c, ldc, alpha, load_c);
  for (; i0 < groups; i0 += 4)
    narrow_tile<true, 4, L>(kn, a + i0 * sa.row, sa, b, ldb, c + i0 * ldc, ldc, alpha, load_c);
  for (Index i0 = groups; i0 < m; ++i0)
    narrow_tile<false, 1, L>(kn, a + i0 * sa.row, sa, b, ldb, c + i0 * ldc, ldc, alpha,
                              load_c);
}

/// C(0:m, 0:split) += alpha op(A)(0:m, 0:k) B(0:k, 0:split) with every element summed as
/// Eigen's AVX2 kernel sums it (`paths` from column_paths), one depth block of kc after the
/// other. op(A)(i, k) is a[i * sa.row + k * sa.depth]. With `overwrite`, C's old values are
/// not read: the first depth block adds to zero, as Eigen's kernel does on a zeroed C.
inline void own_gemm(GemmKernel kernel, Index m, const ColumnPaths& paths, Index k, const float* a,
                     AStride sa, const float* b, Index ldb, float* c, Index ldc, float alpha,
                     Index kc, bool overwrite) {
  const bool wide = kernel == GemmKernel::avx512;
  const Index block_cols = wide ? 16 * kAvx512Packets : 8 * kAvx2Packets;
  const Index block_rows = wide ? kAvx512Rows : kAvx2Rows;
  const Index p = paths.plain;
  for (Index k0 = 0; k0 < k; k0 += kc) {
    const Index kn = std::min(kc, k - k0);
    const bool load_c = !overwrite || k0 > 0;
    const float* ak = a + k0 * sa.depth;
    const float* bk = b + k0 * ldb;
    for (Index j0 = 0; j0 < p; j0 += block_cols) {
      const Index width = std::min(block_cols, p - j0);
      const float* bj = bk + j0;
      for (Index i0 = 0; i0 < m; i0 += block_rows) {
        const int rows = int(std::min(block_rows, m - i0));
        const float* ai = ak + i0 * sa.row;
        float* ci = c + i0 * ldc + j0;
        if (wide) {
          const int packets = int((width + 15) / 16);
          const int rest = int(width - 16 * (packets - 1));
          const __mmask16 last = __mmask16((1u << rest) - 1u);
          switch (packets) {
            case 1: avx512::nn_rows<1>(rows, kn, ai, sa, bj, ldb, ci, ldc, alpha, last, load_c); break;
            case 2: avx512::nn_rows<2>(rows, kn, ai, sa, bj, ldb, ci, ldc, alpha, last, load_c); break;
            case 3: avx512::nn_rows<3>(rows, kn, ai, sa, bj, ldb, ci, ldc, alpha, last, load_c); break;
            default: avx512::nn_rows<4>(rows, kn, ai, sa, bj, ldb, ci, ldc, alpha, last, load_c); break;
          }
        } else {
          const avx2::Lanes::Mask whole;
          switch (width / 8) {
            case 1: avx2::nn_rows<1>(rows, kn, ai, sa, bj, ldb, ci, ldc, alpha, whole, load_c); break;
            case 2: avx2::nn_rows<2>(rows, kn, ai, sa, bj, ldb, ci, ldc, alpha, whole, load_c); break;
            default: avx2::nn_rows<3>(rows, kn, ai, sa, bj, ldb, ci, ldc, alpha, whole, load_c); break;
          }
        }
      }
    }
    if (paths.one_packet > p)
      narrow_columns<Lanes8>(m, kn, ak, sa, bk + p, ldb, c + p, ldc, alpha, load_c, wide);
    if (paths.split > paths.one_packet)
      narrow_columns<Lanes4>(m, kn, ak, sa, bk + paths.one_packet, ldb, c + paths.one_packet, ldc,
                             alpha, load_c);
  }
}

#endif  // APES_AD_OWN_GEMM

}  // namespace detail
}  // namespace apes::ad
