#include "core/worker_pool.hpp"

#include <chrono>
#include <stdexcept>
#include <utility>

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
  try {
    for (int t = 1; t < threads_; ++t) {
      workers_.emplace_back([this, t, on_worker_start] { worker_main(t, on_worker_start); });
    }
  } catch (...) {
    // A thread could not be created (std::system_error): the started ones must not outlive
    // this constructor as joinable threads (that would end the process).
    shut_down();
    throw;
  }
  // Return once every worker has run its start hook, so a caller that checks the workers'
  // scheduling right after construction sees it applied.
  std::uint32_t s;
  while ((s = started_.load(std::memory_order_acquire)) != static_cast<std::uint32_t>(threads_ - 1)) {
    started_.wait(s, std::memory_order_acquire);
  }
  if (failed_.load(std::memory_order_acquire)) {
    shut_down();
    throw std::runtime_error(failure_.empty() ? "a worker thread failed to start" : failure_);
  }
}

WorkerPool::~WorkerPool() { shut_down(); }

void WorkerPool::shut_down() noexcept {
  stop_.store(true, std::memory_order_seq_cst);
  epoch_.fetch_add(1, std::memory_order_seq_cst);
  epoch_.notify_all();
  for (std::thread& w : workers_)
    if (w.joinable()) w.join();
  workers_.clear();
}

void WorkerPool::record_failure(int index, const char* stage, const char* what) noexcept {
  bool expected = false;
  if (!failed_.compare_exchange_strong(expected, true, std::memory_order_acq_rel)) return;
  try {
    failure_ = "worker thread " + std::to_string(index) + " of " + std::to_string(threads_) + ": " +
               stage + " failed: " + what;
  } catch (...) {
    failure_.clear();  // no memory for the words: the failure is still reported, without them
  }
}

void WorkerPool::worker_main(int index, const std::function<void()>& on_start) noexcept {
  if (on_start) {
    try {
      on_start();
    } catch (const std::exception& e) {
      record_failure(index, "its start hook", e.what());
    } catch (...) {
      record_failure(index, "its start hook", "unknown exception");
    }
  }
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
    try {
      task_(ctx_, index);
    } catch (const std::exception& e) {
      record_failure(index, "a task", e.what());
    } catch (...) {
      record_failure(index, "a task", "unknown exception");
    }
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
  // The caller's share: an exception from it waits for the workers (they use ctx) below.
  std::exception_ptr own;
  try {
    fn(ctx, 0);
  } catch (...) {
    own = std::current_exception();
  }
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
  if (own || failed_.load(std::memory_order_acquire)) {
    std::string what = std::move(failure_);
    failure_.clear();
    failed_.store(false, std::memory_order_release);
    if (own) std::rethrow_exception(own);
    throw std::runtime_error(what.empty() ? "a worker thread's task failed" : what);
  }
}

}  // namespace kudaku::core
