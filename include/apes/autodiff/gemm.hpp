// An allocation-free matrix product: C (+)= op(A) op(B) on row-major storage, with Eigen's own
// packing and register kernels but a packing workspace that persists across calls; in float,
// apes's own register kernel (gemm_kernel.hpp) computes all but the last few columns of C with
// Eigen's bits, at AVX-512's width where the CPU has it.
//
// Why: `C.noalias() = A * B` builds a fresh `gemm_blocking_space` for every large product and
// heap-allocates its packed blocks whenever they exceed EIGEN_STACK_ALLOCATION_LIMIT (128 KiB),
// and its OpenMP path heap-allocates a packed rhs block per thread on every call. A training
// step would then allocate several times per layer. Here each thread owns a
// `level3_blocking` whose buffers only grow, so after the first call of a given shape no
// product allocates. The arithmetic is Eigen's sequential Goto algorithm
// (`general_matrix_matrix_product::run`) with block sizes that depend on the shape alone (not on
// the CPU's caches, as Eigen's own do). With OpenMP builds the output of a large product is split
// into independent row or column panels, one per thread (the operand packed twice is the smaller
// one), as many as Eigen::nbThreads() (OMP_NUM_THREADS, omp_set_num_threads,
// Eigen::setNbThreads). The split changes no bits (gemm_dispatch): a product's bits depend
// neither on the thread count nor on the CPU (docs/reproduce.md, "Same seed, another CPU").
//
// The panels run on the workspace's own helper threads (GemmPool below), not in an OpenMP
// parallel region. libgomp's threads spin for about 300,000 pause instructions (milliseconds on
// this machine) after every region before they sleep, and when other processes want the cores
// that spinning takes CPU time from the thread with work and from the neighbours: on a 2-core
// machine shared with two compilers, a 128-row training step of the attention prior took
// 96 ms with two OpenMP threads against 4 ms with one (docs/performance.md, "Attention prior").
// The helpers spin for at most 50 µs, then sleep in the kernel, and the calling thread claims
// panels too, so a helper that the scheduler has not run yet is never waited for: the caller
// computes its panel itself. Each panel is always computed the same way (same bounds, same
// kernel, same packing buffers: panel t's), whichever thread takes it, so results do not
// depend on scheduling, and a later call
// never finds a thread whose buffers have not grown yet (a helper that sat out the first call
// would otherwise allocate in a later one).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <concepts>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <thread>
#include <type_traits>
#include <vector>

#include "apes/autodiff/gemm_kernel.hpp"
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

/// Splits `extent` into the fewest equal blocks of at most `max_block`, each a multiple of
/// `multiple` (the last one may be shorter).
inline Index even_block(Index extent, Index max_block, Index multiple) {
  max_block = std::max(multiple, max_block / multiple * multiple);
  if (extent <= max_block) return extent;
  const Index blocks = (extent + max_block - 1) / max_block;
  const Index per = (extent + blocks - 1) / blocks;
  return std::min(max_block, (per + multiple - 1) / multiple * multiple);
}

/// The blocking of Eigen's Goto algorithm over persistent buffers, for one product shape of a
/// row-major destination. The block sizes are a function of the shape alone, from a fixed cache
/// budget (kL1Bytes, kL2Bytes), never from the cache sizes that Eigen reads from the CPU at run
/// time: the depth block kc decides how each output's sum is split into partial sums, so a
/// blocking read from the CPU would give other bits on a CPU with another L1 (docs/reproduce.md,
/// "Same seed, another CPU").
template <class S>
class PersistentBlocking : public Eigen::internal::level3_blocking<S, S> {
 public:
  /// A 32 KiB L1 data cache (the smallest among x86-64-v3 CPUs) and half of a 1.5 MiB L2 (Eigen's
  /// own conservative figure per core) for the packed operands.
  static constexpr Index kL1Bytes = 32 * 1024;
  static constexpr Index kL2Bytes = 768 * 1024;

  void setup(Index rows, Index cols, Index depth) {
    using Traits = Eigen::internal::gebp_traits<S, S>;
    constexpr Index mr = Traits::mr, nr = Traits::nr, sz = Index(sizeof(S));
    // A row-major product is run as its transpose: the kernel's "m" is our cols, its "n" our rows.
    const Index m = cols, n = rows, k = depth;
    // kc: an mr x kc panel of the lhs, a kc x nr panel of the rhs and the mr x nr accumulators in
    // L1; a multiple of 8, the kernel's peeling of k.
    const Index max_kc = (kL1Bytes - mr * nr * sz) / ((mr + nr) * sz);
    this->m_kc = even_block(k, max_kc, 8);
    const Index kc = this->m_kc;
    // mc: the packed lhs block (mc x kc) in the L2 budget.
    this->m_mc = even_block(m, kL2Bytes / (kc * sz), mr);
    // nc: the packed rhs block (kc x nc) beside the lhs block in L1 when the whole lhs block fits
    // there, else in the L2 budget.
    const Index lhs_bytes = this->m_mc * kc * sz;
    const Index l1_left = kL1Bytes - mr * nr * sz - lhs_bytes;
    const Index max_nc = l1_left >= nr * kc * sz ? l1_left / (kc * sz) : kL2Bytes / (kc * sz);
    this->m_nc = even_block(n, max_nc, nr);
    this->m_blockA = a_.reserve(std::size_t(this->m_mc * this->m_kc));
    this->m_blockB = b_.reserve(std::size_t(this->m_kc * this->m_nc));
  }
  std::size_t bytes() const { return (a_.size() + b_.size() + t_.size()) * sizeof(S); }
  /// Room for a transposed copy of an operand (apes's own kernel reads B as stored).
  S* transposed(std::size_t n) { return t_.reserve(n); }

 private:
  GrowBuffer<S> a_, b_, t_;
};

}  // namespace detail

namespace detail {

/// Helper threads that run the chunks of one job together with the calling thread.
///
/// run(task, ctx, chunks) calls task(ctx, c) once for every chunk c in [0, chunks); the caller
/// and the helpers each claim the next unclaimed chunk until none are left, so which thread runs
/// a chunk varies from call to call: a task must keep per-chunk state by chunk, never by thread
/// (gemm's packing buffers are the panel's, so they have grown for every panel after one call). The caller returns when every chunk is done. A job is
/// published as one 64-bit word (generation << 32 | next chunk), so a helper that wakes late
/// sees a later generation (or no chunk left) and does nothing. Helpers spin for kSpin after a
/// job, then sleep on the word (std::atomic::wait, a futex); the caller waits the same way for
/// chunks a helper is still computing. Not for concurrent use: one caller at a time.
class GemmPool {
 public:
  using Task = void (*)(void* ctx, int chunk);

  explicit GemmPool(int helpers) {
    threads_.reserve(std::size_t(helpers));
    for (int i = 0; i < helpers; ++i) threads_.emplace_back([this] { serve(); });
  }
  GemmPool(const GemmPool&) = delete;
  GemmPool& operator=(const GemmPool&) = delete;
  ~GemmPool() {
    stop_.store(true, std::memory_order_relaxed);
    state_.fetch_add(kGeneration, std::memory_order_release);
    state_.notify_all();
    for (std::thread& t : threads_) t.join();
  }

  int helpers() const { return int(threads_.size()); }

  void run(Task task, void* ctx, int chunks) {
    task_.store(task, std::memory_order_relaxed);
    ctx_.store(ctx, std::memory_order_relaxed);
    chunks_.store(chunks, std::memory_order_relaxed);
    done_.store(0, std::memory_order_relaxed);
    const std::uint64_t gen =
        (state_.load(std::memory_order_relaxed) & kGenerationMask) + kGeneration;
    state_.store(gen, std::memory_order_release);  // chunk 0 is next
    state_.notify_all();
    work(gen);
    int d = done_.load(std::memory_order_acquire);
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; d < chunks; ++i) {
      if (i % 64 == 63 && std::chrono::steady_clock::now() - t0 > kSpin) {
        done_.wait(d, std::memory_order_acquire);
      } else {
        pause();
      }
      d = done_.load(std::memory_order_acquire);
    }
  }

 private:
  static constexpr std::uint64_t kGeneration = std::uint64_t(1) << 32;
  static constexpr std::uint64_t kGenerationMask = ~(kGeneration - 1);
  static constexpr std::chrono::microseconds kSpin{50};

  static void pause() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
  }

  /// Claims and runs chunks of generation `gen` until none are left (or a later job started).
  void work(std::uint64_t gen) {
    std::uint64_t s = state_.load(std::memory_order_acquire);
    for (;;) {
      if ((s & kGenerationMask) != gen) return;
      const int chunk = int(s & ~kGenerationMask);
      if (chunk >= chunks_.load(std::memory_order_relaxed)) return;
      if (state_.compare_exchange_weak(s, s + 1, std::memory_order_acq_rel,
                                       std::memory_order_acquire)) {
        // A claimed chunk keeps its job alive: task_ and ctx_ are this generation's.
        task_.load(std::memory_order_relaxed)(ctx_.load(std::memory_order_relaxed), chunk);
        done_.fetch_add(1, std::memory_order_acq_rel);
        done_.notify_all();
        s = state_.load(std::memory_order_acquire);
      }
    }
  }

  void serve() {
    std::uint64_t seen = state_.load(std::memory_order_acquire) & kGenerationMask;
    auto idle_since = std::chrono::steady_clock::now();
    for (int i = 0;; ++i) {
      const std::uint64_t s = state_.load(std::memory_order_acquire);
      if (stop_.load(std::memory_order_relaxed)) return;
      if ((s & kGenerationMask) != seen) {
        seen = s & kGenerationMask;
        work(seen);
        idle_since = std::chrono::steady_clock::now();
        i = 0;
      } else if (i % 64 == 63 && std::chrono::steady_clock::now() - idle_since > kSpin) {
        state_.wait(s, std::memory_order_acquire);
      } else {
        pause();
      }
    }
  }

  std::vector<std::thread> threads_;
  std::atomic<std::uint64_t> state_{0};
  std::atomic<int> done_{0};
  std::atomic<int> chunks_{0};
  std::atomic<Task> task_{nullptr};
  std::atomic<void*> ctx_{nullptr};
  std::atomic<bool> stop_{false};
};

}  // namespace detail

/// Packing buffers for `gemm` (one per panel of a parallel product) and the helper threads of
/// its parallel products (started on the first product that uses them). A Tape owns one; keep
/// one alongside any loop that calls `gemm` directly.
template <class S>
class GemmWorkspace {
 public:
  GemmWorkspace() = default;
  GemmWorkspace(GemmWorkspace&&) noexcept = default;
  GemmWorkspace& operator=(GemmWorkspace&&) noexcept = default;

  /// Makes room for `threads` panels' blockings (allocates only when it grows).
  void reserve_threads(int threads) {
    while (int(blocks_.size()) < threads)
      blocks_.push_back(std::make_unique<detail::PersistentBlocking<S>>());
  }
  detail::PersistentBlocking<S>& thread(int t) { return *blocks_[std::size_t(t)]; }
  /// A pool with at least `helpers` helper threads (a larger one is started when needed).
  detail::GemmPool& pool(int helpers) {
    if (!pool_ || pool_->helpers() < helpers) {
      pool_.reset();
      pool_ = std::make_unique<detail::GemmPool>(helpers);
    }
    return *pool_;
  }

  /// Bytes currently held by the packing buffers.
  std::size_t bytes() const {
    std::size_t b = 0;
    for (const auto& p : blocks_) b += p->bytes();
    return b;
  }

 private:
  std::vector<std::unique_ptr<detail::PersistentBlocking<S>>> blocks_;
  std::unique_ptr<detail::GemmPool> pool_;  // declared last: its helpers stop before blocks_ go
};

namespace detail {

/// Eigen's kernel on one panel: C += alpha op(A) op(B).
template <class S, Trans TA, Trans TB>
void eigen_gemm_panel(Index m, Index n, Index k, const S* a, Index lda, const S* b, Index ldb,
                      S* c, Index ldc, S alpha, PersistentBlocking<S>& blocking) {
  constexpr int lhs_order = TA == Trans::No ? Eigen::RowMajor : Eigen::ColMajor;
  constexpr int rhs_order = TB == Trans::No ? Eigen::RowMajor : Eigen::ColMajor;
  blocking.setup(m, n, k);
  Eigen::internal::general_matrix_matrix_product<Index, S, lhs_order, false, S, rhs_order, false,
                                                 Eigen::RowMajor, 1>::run(m, n, k, a, lda, b, ldb,
                                                                          c, 1, ldc, alpha,
                                                                          blocking, nullptr);
}

/// Whether apes's own kernel (gemm_kernel.hpp) can stand in for Eigen's on op(A) op(B): float,
/// any transposes (a transposed B is copied to its stored form first: k n copies against m k n
/// multiply-adds), and Eigen's kernel the AVX2 one whose order it
/// reproduces (24 x 4 register blocks of 8-float packets). A build for another instruction set
/// (-DAPES_NATIVE=ON on an AVX-512 CPU) keeps Eigen's kernel throughout.
template <class S, Trans TA, Trans TB>
constexpr bool own_kernel_applies() {
#ifdef APES_AD_OWN_GEMM
  using Traits = Eigen::internal::gebp_traits<S, S>;
  return std::is_same_v<S, float> && Traits::mr == 24 && Traits::nr == 4 &&
         Traits::LhsProgress == 8;
#else
  return false;
#endif
}

/// Zeroes C(0:m, j0:n), a panel's columns that Eigen's kernel will accumulate into.
template <class S>
void zero_columns(Index m, Index j0, Index n, S* c, Index ldc) {
  for (Index i = 0; i < m; ++i) std::fill(c + i * ldc + j0, c + i * ldc + n, S(0));
}

/// C += alpha op(A) op(B) on one panel, or with `overwrite` C = alpha op(A) op(B) (C's old
/// values unread: the bits of Eigen's accumulation into a zeroed C).
template <class S, Trans TA, Trans TB>
void gemm_panel(Index m, Index n, Index k, const S* a, Index lda, const S* b, Index ldb, S* c,
                Index ldc, S alpha, PersistentBlocking<S>& blocking, bool overwrite = false) {
#ifdef APES_AD_OWN_GEMM
  if constexpr (own_kernel_applies<S, TA, TB>()) {
    const GemmKernel kernel = gemm_kernel();
    // Where apes's kernel is no faster (bench_gemm_kernel), Eigen's runs: a depth under 8 at
    // AVX2's width (the kernel's stores dominate; at AVX-512's, 0.4-0.65x of Eigen's time), and a
    // transposed B (its copy) unless C has rows enough to share the copy and the kernel runs at
    // AVX-512's width. Either way the bits are the same.
    const bool worth = (k >= 8 || kernel == GemmKernel::avx512) &&
                       (TB == Trans::No || (kernel == GemmKernel::avx512 && m >= 16));
    if (kernel != GemmKernel::eigen && worth) {
      // Every column but the last few (fewer than 4, Eigen's scalar path) goes to apes's kernel,
      // which sums each element as Eigen's would; the rest to Eigen's as a product of their own:
      // its depth blocking (kc) depends on k alone, and its leftover rows of C are the last
      // n mod 4 either way, so each element takes the path and order it takes in the whole
      // product.
      blocking.setup(m, n, k);
      const ColumnPaths paths = column_paths(n, blocking.mc());
      const AStride sa = TA == Trans::No ? AStride{lda, 1} : AStride{1, lda};
      if (paths.split > 0) {
        const S* bk = b;  // op(B) row by row: B(k, 0:n)
        Index ldbk = ldb;
        if constexpr (TB == Trans::Yes) {
          // B is stored n x k: op(B)(k, j) = b[j * ldb + k]; copy the columns apes's kernel reads.
          const Index w = paths.split;
          S* t = blocking.transposed(std::size_t(k * w));
          transpose_into(b, ldb, w, k, t);
          bk = t;
          ldbk = w;
        }
        own_gemm(kernel, m, paths, k, a, sa, bk, ldbk, c, ldc, alpha, blocking.kc(), overwrite);
      }
      if (paths.split < n && overwrite) zero_columns(m, paths.split, n, c, ldc);
      if (paths.split < n)
        eigen_gemm_panel<S, TA, TB>(m, n - paths.split, k, a, lda,
                                    TB == Trans::No ? b + paths.split : b + paths.split * ldb,
                                    ldb, c + paths.split, ldc, alpha, blocking);
      return;
    }
  }
#endif
  if (overwrite) zero_columns(m, Index(0), n, c, ldc);
  eigen_gemm_panel<S, TA, TB>(m, n, k, a, lda, b, ldb, c, ldc, alpha, blocking);
}

template <class S, Trans TA, Trans TB>
void gemm_dispatch(Index m, Index n, Index k, const S* a, Index lda, const S* b, Index ldb, S* c,
                   Index ldc, S alpha, GemmWorkspace<S>& ws, bool overwrite = false) {
  using Traits = Eigen::internal::gebp_traits<S, S>;
  int panels = 1;
#ifdef APES_AD_GEMM_OPENMP
  // Eigen's own rule (Parallelizer.h): at least 50,000 multiply-adds per thread.
  const int max_threads = Eigen::nbThreads();
  const double work = double(m) * double(n) * double(k);
  if (max_threads > 1 && !omp_in_parallel() && work >= 50000.0 * max_threads)
    panels = max_threads;
#endif
  // Split the rows of C (each panel packs all of op(B), k*n) or its columns (each packs all of
  // op(A), m*k): duplicate the smaller operand. Panels start at multiples of the kernel's
  // register blocks (nr rows, mr columns), and the depth blocking depends on k alone, so every
  // element of C is summed by the same micro-kernel path in the same order however many panels
  // there are: the split changes no bits (tests/autodiff/test_linear.cpp; 1,600 random shapes
  // with 1, 2 and 4 panels gave the same bits on 2026-12-23).
  const bool split_rows = n <= m;
  const Index extent = split_rows ? m : n;
  const Index grain = split_rows ? Index(Traits::nr) : Index(Traits::mr);
  Index chunk = (extent / std::max(panels, 1)) / grain * grain;
  if (chunk == 0) panels = 1;
  ws.reserve_threads(panels);
  if (panels == 1) {
    gemm_panel<S, TA, TB>(m, n, k, a, lda, b, ldb, c, ldc, alpha, ws.thread(0), overwrite);
    return;
  }
  // Panel t of `panels`: rows (or columns) [chunk * t, chunk * (t + 1)), the last one to the end.
  struct Job {
    Index m, n, k, lda, ldb, ldc, extent, base;
    const S *a, *b;
    S* c;
    S alpha;
    bool split_rows, overwrite;
    int panels;
    GemmWorkspace<S>* ws;
  };
  Job job{m, n, k, lda, ldb, ldc, extent, chunk, a, b, c, alpha, split_rows, overwrite, panels,
          &ws};
  auto panel = [](void* ctx, int t) {
    const Job& j = *static_cast<const Job*>(ctx);
    const Index start = j.base * t;
    const Index len = (t + 1 == j.panels) ? j.extent - start : j.base;
    if (len <= 0) return;
    PersistentBlocking<S>& blocking = j.ws->thread(t);  // panel t's, whichever thread runs it
    if (j.split_rows) {
      const S* as = TA == Trans::No ? j.a + start * j.lda : j.a + start;
      gemm_panel<S, TA, TB>(len, j.n, j.k, as, j.lda, j.b, j.ldb, j.c + start * j.ldc, j.ldc,
                            j.alpha, blocking, j.overwrite);
    } else {
      const S* bs = TB == Trans::No ? j.b + start : j.b + start * j.ldb;
      gemm_panel<S, TA, TB>(j.m, len, j.k, j.a, j.lda, bs, j.ldb, j.c + start, j.ldc, j.alpha,
                            blocking, j.overwrite);
    }
  };
  ws.pool(panels - 1).run(panel, &job, panels);
}

template <class S, Trans TA, Trans TB, class MA, class MB>
void small_product(Matrix<S>& c, const MA& a, const MB& b, S alpha) {
  // Tiny products (Eigen's coefficient-based rule): c += alpha op(a) op(b), no packing.
  if constexpr (TA == Trans::No && TB == Trans::No) c.noalias() += alpha * a.lazyProduct(b);
  if constexpr (TA == Trans::No && TB == Trans::Yes)
    c.noalias() += alpha * a.lazyProduct(b.transpose());
  if constexpr (TA == Trans::Yes && TB == Trans::No)
    c.noalias() += alpha * a.transpose().lazyProduct(b);
  if constexpr (TA == Trans::Yes && TB == Trans::Yes)
    c.noalias() += alpha * a.transpose().lazyProduct(b.transpose());
}

template <class S, Trans TA, Trans TB, class MA, class MB>
void vector_product(Matrix<S>& c, const MA& a, const MB& b, Index m, Index n, Index k,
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

template <class S, Trans TA, Trans TB, class MA, class MB>
void gemm_typed(Matrix<S>& c, const MA& a, const MB& b, S alpha, bool accumulate,
                GemmWorkspace<S>& ws) {
  const Index m = TA == Trans::No ? a.rows() : a.cols();
  const Index k = TA == Trans::No ? a.cols() : a.rows();
  const Index n = TB == Trans::No ? b.cols() : b.rows();
  if (!accumulate) c.resize(m, n);
  if (m == 0 || n == 0) return;
  const bool packed = m + n + k >= EIGEN_GEMM_TO_COEFFBASED_THRESHOLD && m != 1 && n != 1;
  // Eigen's kernels accumulate, as Eigen's own `=` product does; a packed product zeroes what
  // its panels hand to Eigen's kernel, and apes's kernel adds its first depth block to zero.
  if (!accumulate && (!packed || k == 0)) c.setZero();
  if (k == 0) return;
  if (m + n + k < EIGEN_GEMM_TO_COEFFBASED_THRESHOLD) {
    small_product<S, TA, TB>(c, a, b, alpha);
  } else if (m == 1 || n == 1) {
    vector_product<S, TA, TB>(c, a, b, m, n, k, alpha);
  } else {
    gemm_dispatch<S, TA, TB>(m, n, k, a.data(), a.outerStride(), b.data(), b.outerStride(),
                             c.data(), c.cols(), alpha, ws, !accumulate);
  }
}

}  // namespace detail

/// A row-major operand of `gemm`: a Matrix<S>, or a Map of one or of consecutive rows of one
/// (rows of a row-major matrix are contiguous, with the matrix's width as their stride).
template <class M, class S>
concept GemmOperand = std::is_same_v<typename M::Scalar, S> && bool(M::IsRowMajor) &&
                      M::InnerStrideAtCompileTime == 1 && requires(const M& m) {
                        { m.data() } -> std::convertible_to<const S*>;
                        m.outerStride();
                      };

/// C = alpha op(A) op(B) (accumulate = false; C is resized) or C += alpha op(A) op(B)
/// (accumulate = true; C must already have the product's shape). Shapes are not checked here:
/// `matmul` checks them. No heap allocation once `ws` has seen the shape and transposes.
template <class S, class MA, class MB>
  requires GemmOperand<MA, S> && GemmOperand<MB, S>
void gemm(Matrix<S>& c, const MA& a, Trans ta, const MB& b, Trans tb, S alpha, bool accumulate,
          GemmWorkspace<S>& ws) {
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
