// A counting replacement of the global operator new, for tests that assert a code path makes no
// heap allocation (World::step, docs/architecture.md, real-time rules). Include it in exactly one
// translation unit of a test program. It counts the calls of every thread (a worker pool's too)
// while g_counting is set.
#pragma once

#include <atomic>
#include <cstdlib>
#include <new>

namespace kudaku::test {
inline std::atomic<long> g_allocations{0};
inline std::atomic<bool> g_counting{false};
}  // namespace kudaku::test

namespace kudaku::test {
inline void* counted_malloc(std::size_t n) noexcept {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  return std::malloc(n ? n : 1);
}
}  // namespace kudaku::test

// Every form of the plain and array operators (throwing and nothrow) takes its memory from
// malloc and gives it back to free, so each allocation is counted whichever form made it, and a
// delete always meets the allocator its new used (std::get_temporary_buffer, behind
// std::stable_sort, uses the nothrow form: left to the library's, it paired the library's new with
// this free, which AddressSanitizer reports). The aligned forms stay the library's, as a pair.
void* operator new(std::size_t n) {
  if (void* p = kudaku::test::counted_malloc(n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  if (void* p = kudaku::test::counted_malloc(n)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return kudaku::test::counted_malloc(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return kudaku::test::counted_malloc(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
