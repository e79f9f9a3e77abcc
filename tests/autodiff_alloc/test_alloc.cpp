// After one warm-up iteration, a training step (record forward, backward, update) makes no heap
// allocation. This executable replaces the global operator new / delete AND the C allocator
// (malloc, calloc, realloc, posix_memalign, aligned_alloc, memalign; Eigen allocates through
// malloc, libgomp too), forwarding to glibc's __libc_* functions and counting calls while a
// flag is set (counting.hpp). It lives in its own test folder so the replacement affects no other
// test; test_collect_alloc.cpp uses the same counter for stage 2's collection.
// Under AddressSanitizer every block must be ASan's: the C allocator stays ASan's and is counted
// through ASan's allocation hook, and operator new takes its blocks from ASan's malloc.
#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <new>

#include "counting.hpp"

#include <malloc.h>
#include <Eigen/Core>  // declares the C allocator (mm_malloc.h) before the definitions below

#if defined(__SANITIZE_ADDRESS__)
// ASan's interface (sanitizer/allocator_interface.h, which GCC does not ship).
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*)(const volatile void* block,
                                                                  std::size_t size),
                                                         void (*)(const volatile void* block));
#else
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);
}
#endif

namespace apes::test::alloc {
std::atomic<bool> g_counting{false};
std::atomic<long> g_news{0};
std::atomic<long> g_mallocs{0};
}  // namespace apes::test::alloc

namespace {
using apes::test::alloc::g_counting;
using apes::test::alloc::g_mallocs;
using apes::test::alloc::g_news;

void count_malloc() {
  if (g_counting.load(std::memory_order_relaxed)) g_mallocs.fetch_add(1);
}

#if defined(__SANITIZE_ADDRESS__)
thread_local bool t_in_new = false;  // the hook skips the blocks operator new asks malloc for
void* new_block(std::size_t n) {
  t_in_new = true;
  void* p = std::malloc(n);
  t_in_new = false;
  return p;
}
void* new_block_aligned(std::size_t al, std::size_t n) {
  void* p = nullptr;
  t_in_new = true;
  if (posix_memalign(&p, al, n) != 0) p = nullptr;
  t_in_new = false;
  return p;
}
void free_block(void* p) { std::free(p); }
void malloc_hook(const volatile void*, std::size_t) {
  if (!t_in_new) count_malloc();
}
void free_hook(const volatile void*) {}
// Non-zero once installed; "the allocation counter sees ..." below fails otherwise.
[[maybe_unused]] const int g_hooks_installed =
    __sanitizer_install_malloc_and_free_hooks(&malloc_hook, &free_hook);
#else
void* new_block(std::size_t n) { return __libc_malloc(n); }
void* new_block_aligned(std::size_t al, std::size_t n) { return __libc_memalign(al, n); }
void free_block(void* p) { __libc_free(p); }
#endif

void* counted_new(std::size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_news.fetch_add(1);
  if (void* p = new_block(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* counted_new_aligned(std::size_t n, std::align_val_t al) {
  if (g_counting.load(std::memory_order_relaxed)) g_news.fetch_add(1);
  if (void* p = new_block_aligned(static_cast<std::size_t>(al), n ? n : 1)) return p;
  throw std::bad_alloc();
}
}  // namespace

#if !defined(__SANITIZE_ADDRESS__)
extern "C" {
void* malloc(std::size_t n) noexcept {
  count_malloc();
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t m) noexcept {
  count_malloc();
  return __libc_calloc(n, m);
}
void* realloc(void* p, std::size_t n) noexcept {
  count_malloc();
  return __libc_realloc(p, n);
}
void free(void* p) noexcept { __libc_free(p); }
int posix_memalign(void** out, std::size_t al, std::size_t n) noexcept {
  count_malloc();
  void* p = __libc_memalign(al, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
void* aligned_alloc(std::size_t al, std::size_t n) noexcept {
  count_malloc();
  return __libc_memalign(al, n);
}
void* memalign(std::size_t al, std::size_t n) noexcept {
  count_malloc();
  return __libc_memalign(al, n);
}
}
#endif

void* operator new(std::size_t n) { return counted_new(n); }
void* operator new[](std::size_t n) { return counted_new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return counted_new(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return counted_new(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t n, std::align_val_t al) { return counted_new_aligned(n, al); }
void* operator new[](std::size_t n, std::align_val_t al) { return counted_new_aligned(n, al); }
void operator delete(void* p) noexcept { free_block(p); }
void operator delete[](void* p) noexcept { free_block(p); }
void operator delete(void* p, std::size_t) noexcept { free_block(p); }
void operator delete[](void* p, std::size_t) noexcept { free_block(p); }
void operator delete(void* p, std::align_val_t) noexcept { free_block(p); }
void operator delete[](void* p, std::align_val_t) noexcept { free_block(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { free_block(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { free_block(p); }

#include <catch2/catch.hpp>
#include <vector>

#include "apes/autodiff.hpp"
#include "apes/core.hpp"

namespace {

using namespace apes;
using namespace apes::ad;

using apes::test::alloc::Counting;

template <class S>
Matrix<S> random(Rng& rng, Index r, Index c, double scale) {
  Matrix<S> m(r, c);
  for (Index i = 0; i < r; ++i)
    for (Index j = 0; j < c; ++j) m(i, j) = S(rng.uniform(-scale, scale));
  return m;
}

/// The benchmark's network: input mask x ⊙ (d softmax(l)), ReLU MLP d -> h -> h -> k,
/// log-softmax cross-entropy with gather_rows, plus the mask's entropy; plain SGD update.
template <class S>
struct MaskedMlp {
  std::vector<Matrix<S>> value, grad;  // l, w1, b1, w2, b2, w3, b3
  Matrix<S> x;
  std::vector<Index> labels;
  Tape<S> tape;

  MaskedMlp(Rng& rng, Index n, Index d, Index h, Index k) {
    const Index shapes[7][2] = {{1, d}, {d, h}, {1, h}, {h, h}, {1, h}, {h, k}, {1, k}};
    for (const auto& s : shapes) {
      value.push_back(random<S>(rng, s[0], s[1], 0.1));
      grad.push_back(Matrix<S>::Zero(s[0], s[1]));
    }
    x = random<S>(rng, n, d, 1.0);
    for (Index i = 0; i < n; ++i) labels.push_back(Index(rng.below(std::uint64_t(k))));
  }

  S step(S lr) {
    Tape<S>& t = tape;
    t.clear();
    Var<S> p[7];
    for (int i = 0; i < 7; ++i) p[i] = t.leaf(value[std::size_t(i)], grad[std::size_t(i)]);
    const S d = S(x.cols());
    const Var<S> mask = softmax_rows(p[0]) * d;
    const Var<S> xin = t.constant(x) * mask;
    const Var<S> h1 = relu(matmul(xin, p[1]) + p[2]);
    const Var<S> h2 = relu(matmul(h1, p[3]) + p[4]);
    const Var<S> logits = matmul(h2, p[5]) + p[6];
    const Var<S> ce = -mean(gather_rows(log_softmax_rows(logits), labels));
    const Var<S> entropy = -sum(softmax_rows(p[0]) * log_softmax_rows(p[0]));
    const Var<S> loss = ce + entropy * S(0.01);
    t.backward(loss);
    for (std::size_t i = 0; i < 7; ++i) {
      value[i].noalias() -= lr * grad[i];
      grad[i].setZero();
    }
    return loss.value()(0, 0);
  }
};

template <class S>
void check_steady_state(Index n, Index d, Index h, Index k) {
  Rng rng(7);
  MaskedMlp<S> net(rng, n, d, h, k);
  S first = 0;
  long warm = 0;
  {
    Counting counting;
    first = net.step(S(0.05));  // warm-up: the arena and the gemm workspace grow here
    warm = g_news + g_mallocs;
  }
  long news = 0, mallocs = 0;
  S last = first;
  {
    Counting counting;
    for (int it = 0; it < 5; ++it) last = net.step(S(0.05));
    news = g_news;
    mallocs = g_mallocs;
  }
  INFO("batch " << n << ": " << warm << " allocations in the warm-up step, then " << news
                << " operator new and " << mallocs << " malloc-family calls in 5 steps");
  CHECK(warm > 0);  // the counter does see the arena being built
  CHECK(news == 0);
  CHECK(mallocs == 0);
  CHECK(last < first);  // it trains
  CHECK(net.tape.gemm_workspace().bytes() > 0);
}

}  // namespace

TEST_CASE("the allocation counter sees operator new and Eigen's malloc") {
  long news = 0, mallocs = 0;
  {
    Counting counting;
    // A direct call, which the compiler may not elide (a new-expression it may, [expr.new]).
    void* p = ::operator new(sizeof(int));
    ::operator delete(p);
    Matrix<float> m(64, 64);  // Eigen allocates through malloc
    m.setZero();
    news = g_news;
    mallocs = g_mallocs;
  }
  CHECK(news == 1);
  CHECK(mallocs >= 1);
}

TEST_CASE("Eigen's own product allocates a gemm workspace on every call at layer sizes") {
  // Why gemm.hpp exists: plain noalias() products heap-allocate their packing blocks.
  Rng rng(3);
  const Matrix<float> a = random<float>(rng, 256, 512, 1), b = random<float>(rng, 512, 512, 1);
  Matrix<float> c(256, 512);
  c.noalias() = a * b;
  long mallocs = 0;
  {
    Counting counting;
    c.noalias() = a * b;
    mallocs = g_mallocs;
  }
#ifndef EIGEN_USE_BLAS  // with EIGEN_USE_BLAS the product is BLAS's, which manages its own buffers
  CHECK(mallocs > 0);
#endif
  GemmWorkspace<float> ws;
  // One warm-up call of each product: a transposed B also grows apes's kernel's copy of it.
  gemm(c, a, Trans::No, b, Trans::No, 1.0f, false, ws);
  gemm(c, a, Trans::No, b, Trans::Yes, 1.0f, true, ws);
  {
    Counting counting;
    gemm(c, a, Trans::No, b, Trans::No, 1.0f, false, ws);
    gemm(c, a, Trans::No, b, Trans::Yes, 1.0f, true, ws);
    mallocs = g_mallocs;
  }
  CHECK(mallocs == 0);
}

TEST_CASE(
    "a training step of the 256-row 120-512-512-10 masked MLP allocates nothing after "
    "one warm-up step") {
  check_steady_state<float>(256, 120, 512, 10);
}

TEST_CASE(
    "a training step of the 3840-row 120-512-512-10 masked MLP allocates nothing after "
    "one warm-up step") {
  check_steady_state<float>(3840, 120, 512, 10);
}

TEST_CASE("a small double-precision training step allocates nothing after one warm-up step") {
  check_steady_state<double>(16, 6, 9, 3);
}

TEST_CASE("every op records and differentiates without allocating after one warm-up pass") {
  Rng rng(9);
  Matrix<double> a = random<double>(rng, 8, 5, 1), ga = Matrix<double>::Zero(8, 5);
  Matrix<double> r = random<double>(rng, 1, 5, 1), gr = Matrix<double>::Zero(1, 5);
  Matrix<double> c = random<double>(rng, 8, 1, 1), gc = Matrix<double>::Zero(8, 1);
  Matrix<double> mask = Matrix<double>::Ones(8, 5);
  mask(0, 0) = 0;
  Matrix<double> cond = Matrix<double>::Ones(8, 17);
  cond(1, 2) = 0;
  const std::vector<Index> idx{0, 1, 2, 3, 4, 0, 1, 2};
  Tape<double> t;
  auto pass = [&] {
    t.clear();
    const Var<double> x = t.leaf(a, ga), row = t.leaf(r, gr), col = t.leaf(c, gc);
    Var<double> y = (x + row) * col - x / (square(row) + 1.0) + (2.0 - x) * 0.5 / (3.0 + col);
    y = tanh(y) + sigmoid(y) + softplus(y) + relu(y) + clamp(y, -0.5, 0.5) + exp(-square(y));
    y = y + log(square(y) + 1.0) + sqrt(square(y) + 1.0) + minimum(y, x) + maximum(y, x);
    y = concat_cols({y, slice_cols(x, 1, 2), softmax_rows(y), log_softmax_rows(y)});
    y = select(cond, y, -y) + detach(y) * 0.0;
    const Var<double> z = matmul(y, y, Trans::Yes, Trans::No);  // 17 x 17
    const Var<double> loss = mean(z) + sum(row_mean(y)) + sum(col_sum(y)) + sum(col_mean(y)) +
                             sum(row_sum(logsumexp_rows(y))) + mean(gather_rows(x, idx)) +
                             masked_mean(x, mask) - 1.0 / (1.0 + sum(square(x)));
    t.backward(loss);
    return loss.value()(0, 0);
  };
  const double first = pass();
  double again = 0;
  long news = 0, mallocs = 0;
  {
    Counting counting;
    again = pass();
    news = g_news;
    mallocs = g_mallocs;
  }
  CHECK(again == first);
  CHECK(news == 0);
  CHECK(mallocs == 0);
}
