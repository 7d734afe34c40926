#include "core/worker_pool.hpp"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define KUDAKU_CPU_RELAX() _mm_pause()
#else
#define KUDAKU_CPU_RELAX() ((void)0)
#endif

namespace kudaku::core {

namespace {
// Spin iterations before sleeping: long enough to bridge the gap between two phases of one step
// (a few microseconds), short enough that a worker does not burn its core between steps.
constexpr int kSpinIterations = 4000;
}  // namespace

WorkerPool::WorkerPool(int threads, const std::function<void()>& on_worker_start)
    : threads_(threads < 1 ? 1 : threads) {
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
    for (int k = 0; e == seen && k < kSpinIterations; ++k) {
      KUDAKU_CPU_RELAX();
      e = epoch_.load(std::memory_order_acquire);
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
  for (int k = 0; p != 0 && k < kSpinIterations; ++k) {
    KUDAKU_CPU_RELAX();
    p = pending_.load(std::memory_order_acquire);
  }
  while (p != 0) {
    caller_sleeping_.store(1, std::memory_order_seq_cst);
    pending_.wait(p, std::memory_order_seq_cst);
    caller_sleeping_.store(0, std::memory_order_seq_cst);
    p = pending_.load(std::memory_order_acquire);
  }
}

}  // namespace kudaku::core
