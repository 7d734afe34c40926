// Fork-join helpers of the step's phases over core::WorkerPool (internal to core).
//
// ranges(count, fn): fn(begin, end, thread) over contiguous ranges of [0, count), one per thread
// (thread t takes [t count / T, (t + 1) count / T)). Use it where what a range computes does not
// depend on where the range starts and ends (per-spring and per-mass work, integer counts).
// chunks(count, fn): fn(chunk) for every chunk, each thread a contiguous range of chunks. Use it for
// floating-point sums, whose chunks must not depend on the thread count.
#pragma once

#include <cstdint>
#include <type_traits>

#include "core/types.hpp"
#include "core/worker_pool.hpp"

namespace kudaku::core {

class Parallel {
 public:
  Parallel() = default;
  Parallel(WorkerPool* pool, int threads) : pool_(pool), threads_(threads < 1 ? 1 : threads) {}

  int threads() const { return threads_; }

  template <class F>
  void ranges(Index count, F&& fn) const {
    if (threads_ == 1 || count < 2 || pool_ == nullptr) {
      fn(Index{0}, count, 0);
      return;
    }
    using Fn = std::remove_reference_t<F>;
    struct Ctx {
      Fn* fn;
      Index count;
      int threads;
    } ctx{&fn, count, threads_};
    pool_->run(
        [](void* p, int t) {
          const Ctx& c = *static_cast<const Ctx*>(p);
          const auto T = static_cast<std::uint64_t>(c.threads);
          const auto b = static_cast<Index>(c.count * static_cast<std::uint64_t>(t) / T);
          const auto e = static_cast<Index>(c.count * static_cast<std::uint64_t>(t + 1) / T);
          (*c.fn)(b, e, t);
        },
        &ctx);
  }

  template <class F>
  void chunks(Index count, F&& fn) const {
    ranges(count, [&fn](Index b, Index e, int) {
      for (Index c = b; c < e; ++c) fn(c);
    });
  }

 private:
  WorkerPool* pool_ = nullptr;
  int threads_ = 1;
};

}  // namespace kudaku::core
