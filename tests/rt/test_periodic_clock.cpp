#include <gtest/gtest.h>

#include "rt/periodic_clock.hpp"

namespace kudaku::rt {
namespace {

constexpr std::int64_t kMs = 1'000'000;

TEST(NextSlot, OnTimeGoesToTheNextSlot) {
  EXPECT_EQ(next_slot(0, kMs, 0, kMs / 2), 1);
  EXPECT_EQ(next_slot(100, kMs, 7, 100 + 7 * kMs + 999'999), 8);
}

TEST(NextSlot, AnOverrunSkipsAheadInsteadOfBursting) {
  // Work of slot 0 ended at 3.5 ms: slots 1..3 are gone, the next is 4 (due at 4 ms).
  EXPECT_EQ(next_slot(0, kMs, 0, 3 * kMs + kMs / 2), 4);
  // Ending exactly on the next deadline is already late: that slot cannot start on time.
  EXPECT_EQ(next_slot(0, kMs, 0, kMs), 2);
}

TEST(PeriodicClock, KeepsAbsoluteDeadlinesAndCountsOverruns) {
  PeriodicClock clock(kMs);
  const std::int64_t t0 = monotonic_ns() + kMs;
  clock.start(t0);
  PeriodicClock::Wake w = clock.wait();
  EXPECT_EQ(w.slot, 0);
  EXPECT_EQ(w.deadline_ns, t0);
  EXPECT_GE(w.lateness_ns, 0);
  // Never wakes before its deadline, and deadlines stay on the t0 + k * period grid.
  for (int i = 0; i < 20; ++i) {
    w = clock.wait();
    EXPECT_EQ(w.deadline_ns, t0 + w.slot * kMs);
    EXPECT_GE(monotonic_ns(), w.deadline_ns);
  }
  const std::int64_t before = w.slot;
  // Simulate 3.5 periods of work: the clock must skip, not burst.
  sleep_until_ns(monotonic_ns() + 3 * kMs + kMs / 2);
  const std::uint64_t overruns_before = clock.overruns();
  w = clock.wait();
  EXPECT_EQ(clock.overruns(), overruns_before + 1);
  EXPECT_GE(w.slot, before + 4);
  EXPECT_GE(clock.skipped_slots(), 3u);
}

}  // namespace
}  // namespace kudaku::rt
