// The tick hooks of ServerLoop::run (server/app/server_loop.cpp) for kudaku-server-probed: every
// heap call of the thread that runs the ticks, between kudaku_tick_probe_begin and _end, is
// counted by tests/dds/alloc_probe.cpp's malloc/free replacements. The publisher, control and
// Cyclone threads are not counted: only what the tick itself does. SIGUSR1 marks a moment (the
// end of the soak's warm-up): the counts since then are reported too, apart from the one-time
// allocations Cyclone makes the first time it sends to a newly matched reader.
#include <signal.h>

#include <atomic>
#include <cstdint>
#include <new>

#include "alloc_probe.hpp"

namespace {

alignas(kudaku::dds::test::AllocProbe) unsigned char g_storage[sizeof(kudaku::dds::test::AllocProbe)];
kudaku::dds::test::AllocProbe* g_probe = nullptr;  // the tick thread only
std::atomic<std::uint64_t> g_allocations{0}, g_frees{0};
std::atomic<bool> g_mark_requested{false};
std::atomic<bool> g_marked{false};
std::atomic<std::uint64_t> g_mark_allocations{0}, g_mark_frees{0};

extern "C" void on_usr1(int) { g_mark_requested.store(true); }

__attribute__((constructor)) void install_mark_handler() {
  struct sigaction sa {};
  sa.sa_handler = on_usr1;
  sa.sa_flags = SA_RESTART;
  ::sigaction(SIGUSR1, &sa, nullptr);
}

}  // namespace

extern "C" void kudaku_tick_probe_begin() noexcept {
  g_probe = new (g_storage) kudaku::dds::test::AllocProbe();
}

extern "C" void kudaku_tick_probe_end() noexcept {
  if (g_probe == nullptr) return;
  const kudaku::dds::test::AllocCounts c = g_probe->counts();
  g_probe->~AllocProbe();
  g_probe = nullptr;
  g_allocations.fetch_add(c.allocations, std::memory_order_relaxed);
  g_frees.fetch_add(c.frees, std::memory_order_relaxed);
  if (g_mark_requested.exchange(false)) {
    g_mark_allocations.store(g_allocations.load());
    g_mark_frees.store(g_frees.load());
    g_marked.store(true);
  }
}

extern "C" bool kudaku_tick_probe_since_mark(std::uint64_t* allocations, std::uint64_t* frees) noexcept {
  if (!g_marked.load()) return false;
  *allocations = g_allocations.load() - g_mark_allocations.load();
  *frees = g_frees.load() - g_mark_frees.load();
  return true;
}

extern "C" void kudaku_tick_probe_counts(std::uint64_t* allocations, std::uint64_t* frees) noexcept {
  *allocations = g_allocations.load(std::memory_order_relaxed);
  *frees = g_frees.load(std::memory_order_relaxed);
}
