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

void* operator new(std::size_t n) {
  if (kudaku::test::g_counting.load(std::memory_order_relaxed))
    kudaku::test::g_allocations.fetch_add(1);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
