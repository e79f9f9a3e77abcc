// The allocation counter of this test executable: test_alloc.cpp replaces the global allocator
// and counts every operator new and malloc-family call while a Counting object is alive.
#pragma once

#include <atomic>

namespace apes::test::alloc {

extern std::atomic<bool> g_counting;
extern std::atomic<long> g_news;     // operator new calls while counting
extern std::atomic<long> g_mallocs;  // malloc-family calls while counting

/// Counts allocations made while alive (no Catch2 macro may run inside its scope).
struct Counting {
  Counting() {
    g_news = 0;
    g_mallocs = 0;
    g_counting = true;
  }
  ~Counting() { g_counting = false; }
  Counting(const Counting&) = delete;
  Counting& operator=(const Counting&) = delete;
};

/// Both kinds so far in this Counting's scope.
inline long allocations() { return g_news.load() + g_mallocs.load(); }

}  // namespace apes::test::alloc
