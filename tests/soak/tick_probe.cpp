// The tick hooks of ServerLoop::run (server/app/server_loop.cpp) for kudaku-server-probed: every
// heap call of the thread that runs the ticks, between kudaku_tick_probe_begin and _end, is
// counted by tests/dds/alloc_probe.cpp's malloc/free replacements. The publisher, control and
// Cyclone threads are not counted: only what the tick itself does. SIGUSR1 marks a moment (the
// end of the soak's warm-up): the counts since then are reported too, apart from the one-time
// allocations Cyclone makes the first time it sends to a newly matched reader.
//
// kudaku_thread_probe_* do the same for a round of the publisher's and the control plane's loops
// and the output thread's writes (ServerLoop::ProbedThread: 1, 2 and 3), each thread counted apart;
// their stacks are never traced.
#include <signal.h>

#include <atomic>
#include <cstdint>
#include <new>

#include "alloc_probe.hpp"

namespace {

alignas(kudaku::dds::test::AllocProbe) unsigned char g_storage[sizeof(kudaku::dds::test::AllocProbe)];
kudaku::dds::test::AllocProbe* g_probe = nullptr;  // the tick thread only

// The other threads: one probe storage per thread, counters per ProbedThread value.
constexpr int kThreads = 4;  // 1 publisher, 2 control plane, 3 output (0 unused)
alignas(kudaku::dds::test::AllocProbe) thread_local unsigned char t_storage[sizeof(kudaku::dds::test::AllocProbe)];
thread_local kudaku::dds::test::AllocProbe* t_probe = nullptr;
std::atomic<std::uint64_t> g_thread_allocations[kThreads], g_thread_frees[kThreads];
std::atomic<bool> g_thread_mark_requested[kThreads];
std::atomic<bool> g_thread_marked[kThreads];
std::atomic<std::uint64_t> g_thread_mark_allocations[kThreads], g_thread_mark_frees[kThreads];
bool valid(int thread) { return thread > 0 && thread < kThreads; }
std::atomic<std::uint64_t> g_allocations{0}, g_frees{0};
std::atomic<bool> g_mark_requested{false};
std::atomic<bool> g_marked{false};
std::atomic<std::uint64_t> g_mark_allocations{0}, g_mark_frees{0};

extern "C" void on_usr1(int) {
  g_mark_requested.store(true);
  for (auto& r : g_thread_mark_requested) r.store(true);
}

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
    kudaku::dds::test::trace_from_now();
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

extern "C" void kudaku_thread_probe_begin(int thread) noexcept {
  if (!valid(thread) || t_probe != nullptr) return;
  t_probe = new (t_storage) kudaku::dds::test::AllocProbe(false);
}

extern "C" void kudaku_thread_probe_end(int thread) noexcept {
  if (!valid(thread) || t_probe == nullptr) return;
  const kudaku::dds::test::AllocCounts c = t_probe->counts();
  t_probe->~AllocProbe();
  t_probe = nullptr;
  g_thread_allocations[thread].fetch_add(c.allocations, std::memory_order_relaxed);
  g_thread_frees[thread].fetch_add(c.frees, std::memory_order_relaxed);
  if (g_thread_mark_requested[thread].exchange(false)) {
    g_thread_mark_allocations[thread].store(g_thread_allocations[thread].load());
    g_thread_mark_frees[thread].store(g_thread_frees[thread].load());
    g_thread_marked[thread].store(true);
  }
}

extern "C" void kudaku_thread_probe_counts(int thread, std::uint64_t* allocations,
                                           std::uint64_t* frees) noexcept {
  *allocations = valid(thread) ? g_thread_allocations[thread].load(std::memory_order_relaxed) : 0;
  *frees = valid(thread) ? g_thread_frees[thread].load(std::memory_order_relaxed) : 0;
}

extern "C" bool kudaku_thread_probe_since_mark(int thread, std::uint64_t* allocations,
                                               std::uint64_t* frees) noexcept {
  if (!valid(thread) || !g_thread_marked[thread].load()) return false;
  *allocations = g_thread_allocations[thread].load() - g_thread_mark_allocations[thread].load();
  *frees = g_thread_frees[thread].load() - g_thread_mark_frees[thread].load();
  return true;
}
