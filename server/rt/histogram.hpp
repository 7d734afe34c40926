// A lock-free, fixed-size histogram of durations [ns] for the real-time loop.
//
// One thread records (the tick: a few relaxed atomic adds, no allocation, no locks); any other
// thread may read percentiles at the same time. Buckets are log-linear: exact below 64 ns, then
// 32 buckets per power of two (a bucket is at most 1/32 = 3.1% wide relative to its value), up to
// 2^40 ns (18 min); larger values land in the last bucket. The maximum is kept exactly.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

namespace kudaku::rt {

class Histogram {
 public:
  static constexpr int kSubBits = 5;                       // 32 sub-buckets per octave
  static constexpr int kSub = 1 << kSubBits;
  static constexpr int kMaxExponent = 40;                  // values up to 2^40 ns
  static constexpr int kBuckets = (kMaxExponent - kSubBits + 1) * kSub + kSub;

  Histogram() noexcept { reset(); }
  Histogram(const Histogram&) = delete;
  Histogram& operator=(const Histogram&) = delete;

  /// Records one value; negative values count as 0. Single writer. Never allocates or blocks.
  void record(std::int64_t value_ns) noexcept;

  /// Clears every count. Not concurrent with record().
  void reset() noexcept;

  std::uint64_t count() const noexcept { return count_.load(std::memory_order_relaxed); }
  std::int64_t max() const noexcept { return max_.load(std::memory_order_relaxed); }
  /// Mean of the recorded values [ns] (0 when empty).
  double mean() const noexcept;

  /// The value at quantile q in [0, 1] (nearest rank), reported as the upper edge of its bucket
  /// but never above max(): so p100 == max and p50 of a constant series is that constant within
  /// the bucket width. 0 when empty.
  std::int64_t percentile(double q) const noexcept;

  /// Values recorded in bucket `b` (0 <= b < kBuckets); for publishing the whole histogram.
  std::uint64_t bucket_count(int b) const noexcept {
    return buckets_[static_cast<std::size_t>(b)].load(std::memory_order_relaxed);
  }

  /// Bucket of a value, and the largest value of a bucket (for tests and reports).
  static int bucket_of(std::int64_t value_ns) noexcept;
  static std::int64_t bucket_upper(int bucket) noexcept;

 private:
  std::array<std::atomic<std::uint64_t>, kBuckets> buckets_;
  std::atomic<std::uint64_t> count_{0};
  std::atomic<std::int64_t> max_{0};
  std::atomic<std::int64_t> sum_{0};
};

}  // namespace kudaku::rt
