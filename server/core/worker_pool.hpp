// A persistent pool of worker threads for the fork-join phases of World::step().
//
// run(fn, ctx) calls fn(ctx, t) once for every t in [0, threads()): t = 0 on the calling thread,
// the others on the pool's workers, and returns when all have returned. Waiting is spin-then-wait
// on atomics (C++20 std::atomic wait/notify): a worker spins briefly for the next phase of a step,
// then sleeps until the next step. run() never allocates and takes no lock.
//
// No thread of the pool is ever left joinable: a constructor that fails halfway (a thread that
// cannot be created, a start hook that throws) stops and joins the workers it started before it
// throws, and the destructor joins them all. Nothing leaves a worker: an exception of the start
// hook or of a task is caught on the worker and rethrown, naming the worker, by the constructor or
// by run() once every thread of the phase is done.
#pragma once

#include <atomic>
#include <cstdint>
#include <exception>
#include <functional>
#include <string>
#include <thread>
#include <vector>

namespace kudaku::core {

class WorkerPool {
 public:
  using Task = void (*)(void* ctx, int thread);

  /// threads >= 1 (1: no worker is started). on_worker_start, when set, runs once on each worker
  /// thread before it takes any work (e.g. to set its scheduling policy or CPU affinity). A waiting
  /// thread spins for spin_us microseconds before it sleeps. Throws what std::thread throws when a
  /// thread cannot be created, or std::runtime_error ("worker thread 2 of 3: its start
  /// hook failed: ...") when a start hook throws; either way after joining every worker it had started.
  WorkerPool(int threads, const std::function<void()>& on_worker_start, int spin_us = 200);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int threads() const { return threads_; }

  /// fn(ctx, t) for t = 0 .. threads() - 1; returns when all are done. When fn throws (the
  /// step's tasks do not), run() still waits for every thread, then rethrows: the caller's own
  /// exception, or else std::runtime_error naming the first worker whose task threw. The pool
  /// stays usable.
  void run(Task fn, void* ctx);

 private:
  void worker_main(int index, const std::function<void()>& on_start) noexcept;
  /// Stops and joins every started worker (the destructor, a constructor that failed).
  void shut_down() noexcept;
  /// Records the first failure of a worker ("worker thread 2 of 3: its start hook failed: ...");
  /// later ones are dropped.
  void record_failure(int index, const char* stage, const char* what) noexcept;

  bool spin_done(std::int64_t start_ns) const;

  int threads_ = 1;
  std::int64_t spin_ns_ = 200000;
  std::vector<std::thread> workers_;
  Task task_ = nullptr;
  void* ctx_ = nullptr;
  // Cache-line separated: the caller writes epoch_, the workers write pending_.
  alignas(64) std::atomic<std::uint32_t> epoch_{0};
  std::atomic<std::uint32_t> sleepers_{0};
  std::atomic<bool> stop_{false};
  alignas(64) std::atomic<std::uint32_t> pending_{0};
  std::atomic<std::uint32_t> caller_sleeping_{0};
  std::atomic<std::uint32_t> started_{0};
  // A worker's failure: the first one claims failed_ and writes failure_; read by the thread that
  // waited for the worker (started_ or pending_ order the write before the read).
  std::atomic<bool> failed_{false};
  std::string failure_;
};

}  // namespace kudaku::core
