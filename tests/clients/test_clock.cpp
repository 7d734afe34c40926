#include "kudaku_client/clock.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

namespace kudaku::client {
namespace {

TEST(ClientClock, ScheduleAdvancesOnePeriodWhenOnTime) {
  PeriodicSchedule s(1000, 100);
  EXPECT_EQ(s.next_deadline_ns(), 1000);
  EXPECT_EQ(s.advance(1010), 1100);
  EXPECT_EQ(s.advance(1150), 1200);
  EXPECT_EQ(s.skipped(), 0u);
}

TEST(ClientClock, ScheduleSkipsAheadInsteadOfBursting) {
  PeriodicSchedule s(0, 100);
  // Woke at 350 for deadline 0: deadlines 100, 200, 300 are in the past; next is 400.
  EXPECT_EQ(s.advance(350), 400);
  EXPECT_EQ(s.skipped(), 3u);
  // Exactly on a deadline counts as missed too (the next one must be in the future).
  EXPECT_EQ(s.advance(500), 600);
  EXPECT_EQ(s.skipped(), 4u);
}

TEST(ClientClock, RejectsNonPositivePeriod) {
  EXPECT_THROW(PeriodicSchedule(0, 0), std::invalid_argument);
}

TEST(ClientClock, WaitSleepsUntilTheDeadline) {
  const int64_t start = monotonic_ns();
  PeriodicSchedule s(start, 2'000'000);
  s.wait();  // deadline 0 = start: immediate
  s.wait();  // start + 2 ms
  EXPECT_GE(monotonic_ns(), start + 2'000'000);
  EXPECT_GT(s.next_deadline_ns(), start + 2'000'000);
}

}  // namespace
}  // namespace kudaku::client
