// Statistics for client summaries: running min/max/mean, and a latency histogram that records
// at 1 kHz without allocating (percentiles at 1 us resolution).
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

namespace kudaku::client {

/// Count, min, max and mean of a stream of values. Empty: count 0 and min = max = mean = 0.
class RunningStats {
 public:
  void add(double v) noexcept {
    if (count_ == 0 || v < min_) min_ = v;
    if (count_ == 0 || v > max_) max_ = v;
    sum_ += v;
    ++count_;
  }
  uint64_t count() const noexcept { return count_; }
  double min() const noexcept { return count_ ? min_ : 0.0; }
  double max() const noexcept { return count_ ? max_ : 0.0; }
  double mean() const noexcept { return count_ ? sum_ / static_cast<double>(count_) : 0.0; }

 private:
  uint64_t count_ = 0;
  double min_ = 0, max_ = 0, sum_ = 0;
};

/// Nearest-rank percentile (p in [0, 100]) of `sorted` (ascending); 0 for an empty vector.
double percentile_sorted(const std::vector<double>& sorted, double p);

/// Durations [ns] binned at 1 us up to `range_us`, exact max and mean. Memory is allocated once
/// by the constructor; add() never allocates. Negative durations count as 0, durations beyond the
/// range land in an overflow bin (their percentile reports as the exact max).
class LatencyHistogram {
 public:
  explicit LatencyHistogram(uint32_t range_us = 100'000);

  void add(int64_t ns) noexcept;
  uint64_t count() const noexcept { return count_; }
  /// Nearest-rank percentile [ns] (p in [0, 100]), at 1 us resolution: the upper edge of the bin
  /// holding the rank, capped at the exact max. 0 when empty.
  int64_t percentile_ns(double p) const noexcept;
  int64_t max_ns() const noexcept { return max_ns_; }
  int64_t min_ns() const noexcept { return count_ ? min_ns_ : 0; }
  double mean_ns() const noexcept {
    return count_ ? sum_ns_ / static_cast<double>(count_) : 0.0;
  }
  /// Samples beyond the binned range.
  uint64_t overflow() const noexcept { return bins_.back(); }

 private:
  std::vector<uint64_t> bins_;  // bins_[i]: [i, i+1) us; bins_.back(): overflow
  uint64_t count_ = 0;
  int64_t max_ns_ = 0;
  int64_t min_ns_ = std::numeric_limits<int64_t>::max();
  double sum_ns_ = 0;
};

}  // namespace kudaku::client
