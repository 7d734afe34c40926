#include "core/worker_pool.hpp"

#include <chrono>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define KUDAKU_CPU_RELAX() _mm_pause()
#else
#define KUDAKU_CPU_RELAX() ((void)0)
#endif

namespace kudaku::core {

namespace {
std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
// Pauses between two looks at the clock while spinning.
constexpr int kPausesPerClockRead = 32;
}  // namespace

// The spin bridges the gaps between the phases of one step (microseconds); past spin_us a waiting
// thread sleeps, so a worker does not keep its core busy between steps.
bool WorkerPool::spin_done(std::int64_t start_ns) const { return now_ns() - start_ns >= spin_ns_; }

WorkerPool::WorkerPool(int threads, const std::function<void()>& on_worker_start, int spin_us)
    : threads_(threads < 1 ? 1 : threads),
      spin_ns_(static_cast<std::int64_t>(spin_us < 0 ? 0 : spin_us) * 1000) {
  workers_.reserve(static_cast<std::size_t>(threads_ - 1));
  for (int t = 1; t < threads_; ++t) {
    workers_.emplace_back([this, t, on_worker_start] { worker_main(t, on_worker_start); });
  }
  // Return once every worker has run its start hook, so a caller that checks the workers'
  // scheduling right after construction sees it applied.
  std::uint32_t s;
  while ((s = started_.load(std::memory_order_acquire)) != static_cast<std::uint32_t>(threads_ - 1)) {
    started_.wait(s, std::memory_order_acquire);
  }
}

WorkerPool::~WorkerPool() {
  stop_.store(true, std::memory_order_seq_cst);
  epoch_.fetch_add(1, std::memory_order_seq_cst);
  epoch_.notify_all();
  for (std::thread& w : workers_) w.join();
}

void WorkerPool::worker_main(int index, const std::function<void()>& on_start) {
  if (on_start) on_start();
  started_.fetch_add(1, std::memory_order_release);
  started_.notify_all();
  std::uint32_t seen = 0;
  for (;;) {
    std::uint32_t e = epoch_.load(std::memory_order_acquire);
    if (e == seen) {
      const std::int64_t t0 = now_ns();
      for (int k = 1; e == seen; ++k) {
        KUDAKU_CPU_RELAX();
        e = epoch_.load(std::memory_order_acquire);
        if (k % kPausesPerClockRead == 0 && spin_done(t0)) break;
      }
    }
    while (e == seen) {
      sleepers_.fetch_add(1, std::memory_order_seq_cst);
      epoch_.wait(seen, std::memory_order_seq_cst);
      sleepers_.fetch_sub(1, std::memory_order_seq_cst);
      e = epoch_.load(std::memory_order_acquire);
    }
    seen = e;
    if (stop_.load(std::memory_order_acquire)) return;
    task_(ctx_, index);
    if (pending_.fetch_sub(1, std::memory_order_seq_cst) == 1 &&
        caller_sleeping_.load(std::memory_order_seq_cst) != 0) {
      pending_.notify_all();
    }
  }
}

void WorkerPool::run(Task fn, void* ctx) {
  if (threads_ == 1) {
    fn(ctx, 0);
    return;
  }
  task_ = fn;
  ctx_ = ctx;
  pending_.store(static_cast<std::uint32_t>(threads_ - 1), std::memory_order_relaxed);
  epoch_.fetch_add(1, std::memory_order_seq_cst);  // publishes task_, ctx_ and pending_
  if (sleepers_.load(std::memory_order_seq_cst) != 0) epoch_.notify_all();
  fn(ctx, 0);
  std::uint32_t p = pending_.load(std::memory_order_acquire);
  if (p != 0) {
    const std::int64_t t0 = now_ns();
    for (int k = 1; p != 0; ++k) {
      KUDAKU_CPU_RELAX();
      p = pending_.load(std::memory_order_acquire);
      if (k % kPausesPerClockRead == 0 && spin_done(t0)) break;
    }
  }
  while (p != 0) {
    caller_sleeping_.store(1, std::memory_order_seq_cst);
    pending_.wait(p, std::memory_order_seq_cst);
    caller_sleeping_.store(0, std::memory_order_seq_cst);
    p = pending_.load(std::memory_order_acquire);
  }
}

}  // namespace kudaku::core
