// An allocation-free matrix product: C (+)= op(A) op(B) on row-major storage, with Eigen's own
// packing and register kernels but a packing workspace that persists across calls.
//
// Why: `C.noalias() = A * B` builds a fresh `gemm_blocking_space` for every large product and
// heap-allocates its packed blocks whenever they exceed EIGEN_STACK_ALLOCATION_LIMIT (128 KiB),
// and its OpenMP path heap-allocates a packed rhs block per thread on every call. A training
// step would then allocate several times per layer. Here each thread owns a
// `level3_blocking` whose buffers only grow, so after the first call of a given shape no
// product allocates. The arithmetic is Eigen's sequential Goto algorithm
// (`general_matrix_matrix_product::run`), so results match Eigen's product bit for bit when one
// thread is used. With OpenMP the output is split into independent row or column panels, one
// per thread (the operand packed twice is the smaller one); one thread count is used for all
// large products so libgomp reuses its team (a changing count makes libgomp allocate).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <memory>
#include <vector>

#include "apes/core/types.hpp"

#if defined(EIGEN_HAS_OPENMP) && !defined(EIGEN_USE_BLAS)
#include <omp.h>
#define APES_AD_GEMM_OPENMP 1
#endif

namespace apes::ad {

/// Whether an operand of a product is used as stored (`No`) or transposed (`Yes`).
enum class Trans { No, Yes };

namespace detail {

/// An aligned scalar buffer that only grows.
template <class S>
class GrowBuffer {
 public:
  GrowBuffer() = default;
  GrowBuffer(const GrowBuffer&) = delete;
  GrowBuffer& operator=(const GrowBuffer&) = delete;
  ~GrowBuffer() { Eigen::internal::aligned_free(data_); }
  S* reserve(std::size_t n) {
    if (n > size_) {
      Eigen::internal::aligned_free(data_);
      data_ = static_cast<S*>(Eigen::internal::aligned_malloc(n * sizeof(S)));
      size_ = n;
    }
    return data_;
  }
  std::size_t size() const { return size_; }

 private:
  S* data_ = nullptr;
  std::size_t size_ = 0;
};

/// Eigen's blocking interface over persistent buffers: set up for one product shape of a
/// row-major destination, exactly as Eigen's dynamic gemm_blocking_space<RowMajor> would be.
template <class S>
class PersistentBlocking : public Eigen::internal::level3_blocking<S, S> {
 public:
  void setup(Index rows, Index cols, Index depth) {
    // A row-major product is run as its transpose: the kernel's "m" is our cols.
    this->m_mc = cols;
    this->m_nc = rows;
    this->m_kc = depth;
    Eigen::internal::computeProductBlockingSizes<S, S, 1>(this->m_kc, this->m_mc, this->m_nc,
                                                          Index(1));
    this->m_blockA = a_.reserve(std::size_t(this->m_mc * this->m_kc));
    this->m_blockB = b_.reserve(std::size_t(this->m_kc * this->m_nc));
  }
  std::size_t bytes() const { return (a_.size() + b_.size()) * sizeof(S); }

 private:
  GrowBuffer<S> a_, b_;
};

}  // namespace detail

/// Per-thread packing buffers for `gemm`. A Tape owns one; keep one alongside any loop that
/// calls `gemm` directly.
template <class S>
class GemmWorkspace {
 public:
  GemmWorkspace() = default;
  GemmWorkspace(GemmWorkspace&&) noexcept = default;
  GemmWorkspace& operator=(GemmWorkspace&&) noexcept = default;

  /// Makes room for `threads` per-thread blockings (allocates only when it grows).
  void reserve_threads(int threads) {
    while (int(blocks_.size()) < threads)
      blocks_.push_back(std::make_unique<detail::PersistentBlocking<S>>());
  }
  detail::PersistentBlocking<S>& thread(int t) { return *blocks_[std::size_t(t)]; }

  /// Bytes currently held by the packing buffers.
  std::size_t bytes() const {
    std::size_t b = 0;
    for (const auto& p : blocks_) b += p->bytes();
    return b;
  }

 private:
  std::vector<std::unique_ptr<detail::PersistentBlocking<S>>> blocks_;
};

namespace detail {

template <class S, Trans TA, Trans TB>
void gemm_panel(Index m, Index n, Index k, const S* a, Index lda, const S* b, Index ldb, S* c,
                Index ldc, S alpha, PersistentBlocking<S>& blocking) {
  constexpr int lhs_order = TA == Trans::No ? Eigen::RowMajor : Eigen::ColMajor;
  constexpr int rhs_order = TB == Trans::No ? Eigen::RowMajor : Eigen::ColMajor;
  blocking.setup(m, n, k);
  Eigen::internal::general_matrix_matrix_product<Index, S, lhs_order, false, S, rhs_order, false,
                                                 Eigen::RowMajor, 1>::run(m, n, k, a, lda, b, ldb,
                                                                          c, 1, ldc, alpha,
                                                                          blocking, nullptr);
}

template <class S, Trans TA, Trans TB>
void gemm_dispatch(Index m, Index n, Index k, const S* a, Index lda, const S* b, Index ldb, S* c,
                   Index ldc, S alpha, GemmWorkspace<S>& ws) {
  using Traits = Eigen::internal::gebp_traits<S, S>;
  int threads = 1;
#ifdef APES_AD_GEMM_OPENMP
  // Eigen's own rule (Parallelizer.h): at least 50,000 multiply-adds per thread.
  const int max_threads = Eigen::nbThreads();
  const double work = double(m) * double(n) * double(k);
  if (max_threads > 1 && !omp_in_parallel() && work >= 50000.0 * max_threads) threads = max_threads;
#endif
  // Split the rows of C (each thread packs all of op(B), k*n) or its columns (each packs all of
  // op(A), m*k): duplicate the smaller operand. Panel sizes follow the kernel's register blocks.
  const bool split_rows = n <= m;
  const Index extent = split_rows ? m : n;
  const Index grain = split_rows ? Index(Traits::nr) : Index(Traits::mr);
  Index chunk = (extent / std::max(threads, 1)) / grain * grain;
  if (chunk == 0) threads = 1;
  ws.reserve_threads(threads);
  if (threads == 1) {
    gemm_panel<S, TA, TB>(m, n, k, a, lda, b, ldb, c, ldc, alpha, ws.thread(0));
    return;
  }
#ifdef APES_AD_GEMM_OPENMP
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num();
    const int nt = omp_get_num_threads();
    const Index base = (extent / nt) / grain * grain;
    const Index start = base * t;
    const Index len = (t + 1 == nt) ? extent - start : base;
    if (len > 0) {
      if (split_rows) {
        const S* as = TA == Trans::No ? a + start * lda : a + start;
        gemm_panel<S, TA, TB>(len, n, k, as, lda, b, ldb, c + start * ldc, ldc, alpha,
                              ws.thread(t));
      } else {
        const S* bs = TB == Trans::No ? b + start : b + start * ldb;
        gemm_panel<S, TA, TB>(m, len, k, a, lda, bs, ldb, c + start, ldc, alpha, ws.thread(t));
      }
    }
  }
#endif
}

template <class S, Trans TA, Trans TB>
void small_product(Matrix<S>& c, const Matrix<S>& a, const Matrix<S>& b, S alpha) {
  // Tiny products (Eigen's coefficient-based rule): c += alpha op(a) op(b), no packing.
  if constexpr (TA == Trans::No && TB == Trans::No) c.noalias() += alpha * a.lazyProduct(b);
  if constexpr (TA == Trans::No && TB == Trans::Yes)
    c.noalias() += alpha * a.lazyProduct(b.transpose());
  if constexpr (TA == Trans::Yes && TB == Trans::No)
    c.noalias() += alpha * a.transpose().lazyProduct(b);
  if constexpr (TA == Trans::Yes && TB == Trans::Yes)
    c.noalias() += alpha * a.transpose().lazyProduct(b.transpose());
}

template <class S, Trans TA, Trans TB>
void vector_product(Matrix<S>& c, const Matrix<S>& a, const Matrix<S>& b, Index m, Index n, Index k,
                    S alpha) {
  // Matrix-vector shapes go to Eigen's gemv (no packing workspace). The vector operand and the
  // result are contiguous whatever the transposes, so they are mapped as compile-time vectors:
  // Eigen then instantiates only its gemv, and gemv needs no temporary.
  if (n == 1) {  // c (m x 1) = op(a) (m x k) * op(b) (k x 1)
    Eigen::Map<Vector<S>> cv(c.data(), m);
    const Eigen::Map<const Vector<S>> bv(b.data(), k);
    if constexpr (TA == Trans::No)
      cv.noalias() += alpha * a * bv;
    else
      cv.noalias() += alpha * a.transpose() * bv;
  } else {  // c (1 x n) = op(a) (1 x k) * op(b) (k x n)
    Eigen::Map<RowVector<S>> cv(c.data(), n);
    const Eigen::Map<const RowVector<S>> av(a.data(), k);
    if constexpr (TB == Trans::No)
      cv.noalias() += alpha * av * b;
    else
      cv.noalias() += alpha * av * b.transpose();
  }
}

template <class S, Trans TA, Trans TB>
void gemm_typed(Matrix<S>& c, const Matrix<S>& a, const Matrix<S>& b, S alpha, bool accumulate,
                GemmWorkspace<S>& ws) {
  const Index m = TA == Trans::No ? a.rows() : a.cols();
  const Index k = TA == Trans::No ? a.cols() : a.rows();
  const Index n = TB == Trans::No ? b.cols() : b.rows();
  if (!accumulate) c.resize(m, n);
  if (m == 0 || n == 0) return;
  if (!accumulate) c.setZero();  // Eigen's kernels accumulate, as Eigen's own `=` product does
  if (k == 0) return;
  if (m + n + k < EIGEN_GEMM_TO_COEFFBASED_THRESHOLD) {
    small_product<S, TA, TB>(c, a, b, alpha);
  } else if (m == 1 || n == 1) {
    vector_product<S, TA, TB>(c, a, b, m, n, k, alpha);
  } else {
    gemm_dispatch<S, TA, TB>(m, n, k, a.data(), a.cols(), b.data(), b.cols(), c.data(), c.cols(),
                             alpha, ws);
  }
}

}  // namespace detail

/// C = alpha op(A) op(B) (accumulate = false; C is resized) or C += alpha op(A) op(B)
/// (accumulate = true; C must already have the product's shape). Shapes are not checked here:
/// `matmul` checks them. No heap allocation once `ws` has seen the shape.
template <class S>
void gemm(Matrix<S>& c, const Matrix<S>& a, Trans ta, const Matrix<S>& b, Trans tb, S alpha,
          bool accumulate, GemmWorkspace<S>& ws) {
  if (ta == Trans::No) {
    if (tb == Trans::No)
      detail::gemm_typed<S, Trans::No, Trans::No>(c, a, b, alpha, accumulate, ws);
    else
      detail::gemm_typed<S, Trans::No, Trans::Yes>(c, a, b, alpha, accumulate, ws);
  } else {
    if (tb == Trans::No)
      detail::gemm_typed<S, Trans::Yes, Trans::No>(c, a, b, alpha, accumulate, ws);
    else
      detail::gemm_typed<S, Trans::Yes, Trans::Yes>(c, a, b, alpha, accumulate, ws);
  }
}

}  // namespace apes::ad
