// CLOCK_MONOTONIC time and an absolute-deadline periodic schedule, for client loops.
#pragma once

#include <cstdint>

namespace kudaku::client {

inline constexpr int64_t kNsPerSec = 1'000'000'000;

/// CLOCK_MONOTONIC now [ns]: the clock of every *_time_ns field (docs/protocol.md).
int64_t monotonic_ns() noexcept;

/// Sleeps until CLOCK_MONOTONIC reaches `deadline_ns` (clock_nanosleep, TIMER_ABSTIME; resumed
/// after signals). Returns at once if the deadline has passed.
void sleep_until_ns(int64_t deadline_ns) noexcept;

/// A fixed-period schedule of absolute deadlines t0 + k * period. When a wake-up is later than a
/// whole period, the schedule skips ahead to the next deadline in the future instead of bursting
/// through the missed ones; the skipped deadlines are counted.
class PeriodicSchedule {
 public:
  /// Deadline 0 is `start_ns`. Throws std::invalid_argument for a period <= 0.
  PeriodicSchedule(int64_t start_ns, int64_t period_ns);

  int64_t period_ns() const noexcept { return period_ns_; }
  int64_t start_ns() const noexcept { return start_ns_; }
  /// The deadline the next wait() sleeps until.
  int64_t next_deadline_ns() const noexcept { return start_ns_ + next_index_ * period_ns_; }
  /// Deadlines skipped because a wake-up came a period or more too late.
  uint64_t skipped() const noexcept { return skipped_; }

  /// Advances past the deadline `now_ns` has reached, skipping whole missed periods. Returns the
  /// deadline to sleep until. Pure bookkeeping (no sleep), so it is testable.
  int64_t advance(int64_t now_ns) noexcept;

  /// Sleeps until the next deadline; returns the wake-up lateness [ns] (>= 0).
  int64_t wait() noexcept;

 private:
  int64_t start_ns_;
  int64_t period_ns_;
  int64_t next_index_ = 0;
  uint64_t skipped_ = 0;
};

}  // namespace kudaku::client
