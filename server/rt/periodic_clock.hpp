// An absolute-deadline periodic schedule on CLOCK_MONOTONIC.
//
// Slot s is due at t0 + s * period. The loop sleeps with clock_nanosleep(TIMER_ABSTIME) until the
// slot's deadline, so a late wake-up never shifts the schedule (no drift, unlike relative sleeps).
// When the work of a slot ends after the next slot's deadline, that is an overrun: it is counted
// and the schedule skips ahead to the first deadline still in the future instead of running the
// missed slots back to back (bursting). Simulated time is not this class's business: the caller
// counts ticks it executed, whatever slots were skipped.
#pragma once

#include <cstdint>

namespace kudaku::rt {

/// CLOCK_MONOTONIC now [ns].
std::int64_t monotonic_ns() noexcept;

/// Sleeps until CLOCK_MONOTONIC reaches `deadline_ns` (absolute), resuming after signals.
void sleep_until_ns(std::int64_t deadline_ns) noexcept;

/// Where the schedule goes after a slot whose work ended at `now_ns` (pure function, testable
/// without a clock). Returns the next slot to wait for: `slot + 1` if its deadline is still ahead,
/// otherwise the first slot whose deadline is after `now_ns` (skip ahead).
std::int64_t next_slot(std::int64_t t0_ns, std::int64_t period_ns, std::int64_t slot,
                       std::int64_t now_ns) noexcept;

class PeriodicClock {
 public:
  /// `period_ns` > 0.
  explicit PeriodicClock(std::int64_t period_ns) noexcept : period_ns_(period_ns) {}

  /// Sets slot 0's deadline. The first wait() returns at once (slot 0 is due at t0).
  void start(std::int64_t t0_ns) noexcept;
  void start_now() noexcept { start(monotonic_ns()); }

  struct Wake {
    std::int64_t slot = 0;         ///< schedule slot woken for
    std::int64_t deadline_ns = 0;  ///< t0 + slot * period
    std::int64_t lateness_ns = 0;  ///< wake-up time minus deadline (>= 0 in practice)
  };

  /// Sleeps until the current slot's deadline and returns it; then the slot is consumed and the
  /// next call waits for the following one (or skips ahead, see next_slot). Never throws.
  Wake wait() noexcept;

  std::int64_t period_ns() const noexcept { return period_ns_; }
  std::int64_t t0_ns() const noexcept { return t0_ns_; }
  /// Slots whose work ended after the next slot's deadline.
  std::uint64_t overruns() const noexcept { return overruns_; }
  /// Slots never run because of skipping ahead.
  std::uint64_t skipped_slots() const noexcept { return skipped_; }

 private:
  std::int64_t period_ns_;
  std::int64_t t0_ns_ = 0;
  std::int64_t slot_ = 0;      // slot the next wait() waits for
  bool started_slot_ = false;  // a slot has been returned and its work is in progress
  std::uint64_t overruns_ = 0;
  std::uint64_t skipped_ = 0;
};

}  // namespace kudaku::rt
