// Test helper: counts heap allocations made by the calling thread. It replaces malloc and its
// relatives for the whole test executable (each forwards to glibc's allocator), so include it
// from exactly one source file per executable. Under AddressSanitizer the allocator is ASan's:
// a replaced malloc would hand glibc's blocks to ASan's free, so the counter listens to ASan's
// allocation hook instead, which sees malloc, its relatives and operator new alike.
#pragma once

#include <cstddef>
#include <cstdlib>

namespace {
thread_local bool apes_test_counting = false;
thread_local long apes_test_allocations = 0;
inline void apes_test_count() {
  if (apes_test_counting) ++apes_test_allocations;
}
}  // namespace

#if defined(__SANITIZE_ADDRESS__)

// ASan's interface (sanitizer/allocator_interface.h, which GCC does not ship).
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*)(const volatile void* block,
                                                                  std::size_t size),
                                                         void (*)(const volatile void* block));

namespace {
void apes_test_malloc_hook(const volatile void*, std::size_t) { apes_test_count(); }
void apes_test_free_hook(const volatile void*) {}
// Non-zero once installed; the counter's own "sees Eigen allocations" tests fail otherwise.
[[maybe_unused]] const int apes_test_hooks_installed =
    __sanitizer_install_malloc_and_free_hooks(&apes_test_malloc_hook, &apes_test_free_hook);
}  // namespace

#else

extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void* __libc_memalign(std::size_t, std::size_t);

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

#endif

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
