// A persistent pool of worker threads for the fork-join phases of World::step().
//
// run(fn, ctx) calls fn(ctx, t) once for every t in [0, threads()): t = 0 on the calling thread,
// the others on the pool's workers, and returns when all have returned. Waiting is spin-then-wait
// on atomics (C++20 std::atomic wait/notify): a worker spins briefly for the next phase of a step,
// then sleeps until the next step. run() never allocates and takes no lock.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <thread>
#include <vector>

namespace kudaku::core {

class WorkerPool {
 public:
  using Task = void (*)(void* ctx, int thread);

  /// threads >= 1 (1: no worker is started). on_worker_start, when set, runs once on each worker
  /// thread before it takes any work (e.g. to set its scheduling policy or CPU affinity). A waiting
  /// thread spins for spin_us microseconds before it sleeps.
  WorkerPool(int threads, const std::function<void()>& on_worker_start, int spin_us = 200);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int threads() const { return threads_; }

  /// fn(ctx, t) for t = 0 .. threads() - 1; returns when all are done.
  void run(Task fn, void* ctx);

 private:
  void worker_main(int index, const std::function<void()>& on_start);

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
};

}  // namespace kudaku::core
