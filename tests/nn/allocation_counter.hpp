// Test helper: counts heap allocations made by the calling thread. It replaces malloc and its
// relatives for the whole test executable (each forwards to glibc's allocator), so include it
// from exactly one source file per executable.
#pragma once

#include <cstddef>
#include <cstdlib>

extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void* __libc_memalign(std::size_t, std::size_t);

namespace {
thread_local bool apes_test_counting = false;
thread_local long apes_test_allocations = 0;
inline void apes_test_count() {
  if (apes_test_counting) ++apes_test_allocations;
}
}  // namespace

extern "C" {
void* malloc(std::size_t n) noexcept {
  apes_test_count();
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) noexcept {
  apes_test_count();
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) noexcept {
  apes_test_count();
  return __libc_realloc(p, n);
}
void* memalign(std::size_t align, std::size_t n) noexcept {
  apes_test_count();
  return __libc_memalign(align, n);
}
void* aligned_alloc(std::size_t align, std::size_t n) noexcept {
  apes_test_count();
  return __libc_memalign(align, n);
}
int posix_memalign(void** out, std::size_t align, std::size_t n) noexcept {
  apes_test_count();
  void* p = __libc_memalign(align, n);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}

namespace apes::test {

/// Counts this thread's allocations while it lives.
class AllocationCount {
 public:
  AllocationCount() {
    apes_test_allocations = 0;
    apes_test_counting = true;
  }
  ~AllocationCount() { apes_test_counting = false; }
  AllocationCount(const AllocationCount&) = delete;
  AllocationCount& operator=(const AllocationCount&) = delete;
  long operator()() const { return apes_test_allocations; }
};

}  // namespace apes::test
