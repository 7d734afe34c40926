// The feedback bookkeeping of kudaku-latency: losses only where ticks are missing, superseded
// commands only where no feedback was lost, duplicates and restarts apart, and the latency
// summary's percentiles.
#include "latency/feedback_tracker.hpp"
#include "latency/latency_client.hpp"

#include <gtest/gtest.h>

namespace kudaku::latency {
namespace {

TEST(FeedbackTracker, AnUnbrokenStreamLosesNothing) {
  FeedbackTracker t(1);
  for (uint64_t tick = 100; tick < 1100; ++tick) {
    const FeedbackEvent e = t.add(tick, tick - 99);  // one new seq applied every tick
    EXPECT_TRUE(e.counted);
    EXPECT_EQ(e.lost_before, 0u);
    EXPECT_TRUE(e.new_applied);
    EXPECT_EQ(e.superseded, 0u);
  }
  const FeedbackCounters& c = t.counters();
  EXPECT_EQ(c.received, 1000u);
  EXPECT_EQ(c.lost, 0u);
  EXPECT_EQ(c.applied, 1000u);
  EXPECT_EQ(c.superseded, 0u);
  EXPECT_EQ(c.unknown, 0u);
  EXPECT_EQ(c.duplicates, 0u);
}

TEST(FeedbackTracker, GapsAreLossesAndSkippedSeqsAcrossThemAreUnknown) {
  FeedbackTracker t(1);
  t.add(10, 1);
  t.add(11, 2);
  const FeedbackEvent e = t.add(14, 5);  // ticks 12, 13 lost; seqs 3, 4 may have been applied there
  EXPECT_EQ(e.lost_before, 2u);
  EXPECT_EQ(e.superseded, 0u);
  EXPECT_EQ(e.unknown, 2u);
  EXPECT_EQ(t.counters().lost, 2u);
  EXPECT_EQ(t.counters().received, 3u);
}

TEST(FeedbackTracker, ASeqSkippedBetweenConsecutiveTicksWasSuperseded) {
  FeedbackTracker t(1);
  t.add(10, 1);
  const FeedbackEvent e = t.add(11, 3);  // seq 2 arrived and was replaced by 3 before tick 11
  EXPECT_EQ(e.superseded, 1u);
  EXPECT_EQ(t.counters().superseded, 1u);
  // The same seq again at the next tick (no newer command in time): nothing new applied.
  const FeedbackEvent same = t.add(12, 3);
  EXPECT_FALSE(same.new_applied);
  EXPECT_EQ(t.counters().applied, 2u);
}

TEST(FeedbackTracker, DuplicatesAndRestartsAreNotLosses) {
  FeedbackTracker t(1);
  t.add(500, 1);
  t.add(501, 2);
  EXPECT_FALSE(t.add(501, 2).counted);   // the same tick again
  EXPECT_FALSE(t.add(499, 1).counted);   // an older one, late
  const FeedbackEvent r = t.add(0, 3);   // the scene was reset: ticks from 0
  EXPECT_TRUE(r.restarted);
  EXPECT_EQ(r.lost_before, 0u);
  EXPECT_EQ(r.superseded, 0u);
  t.add(1, 4);
  const FeedbackCounters& c = t.counters();
  EXPECT_EQ(c.duplicates, 2u);
  EXPECT_EQ(c.restarts, 1u);
  EXPECT_EQ(c.lost, 0u);
  EXPECT_EQ(c.received, 4u);
}

TEST(FeedbackTracker, SeqsBelowTheClientsFirstAreNotItsOwn) {
  FeedbackTracker t(1001);        // a previous client's last seq was 1000
  EXPECT_FALSE(t.add(7, 1000).new_applied);
  const FeedbackEvent e = t.add(8, 1001);
  EXPECT_TRUE(e.new_applied);
  EXPECT_EQ(e.superseded, 0u);
  EXPECT_EQ(t.counters().applied, 1u);
}

TEST(FeedbackTracker, ResetKeepsTheStreamState) {
  FeedbackTracker t(1);
  t.add(1, 1);
  t.add(3, 2);
  t.reset_counters();
  EXPECT_EQ(t.counters().lost, 0u);
  const FeedbackEvent e = t.add(4, 3);  // continues from tick 3, not a first sample
  EXPECT_EQ(e.lost_before, 0u);
  EXPECT_FALSE(e.first);
  EXPECT_EQ(t.counters().received, 1u);
}

TEST(Distribution, NearestRankPercentiles) {
  std::vector<double> v;
  for (int i = 1000; i >= 1; --i) v.push_back(i);  // 1..1000, unsorted
  const Distribution d = Distribution::of(v);
  EXPECT_EQ(d.count, 1000u);
  EXPECT_DOUBLE_EQ(d.min, 1);
  EXPECT_DOUBLE_EQ(d.p50, 500);
  EXPECT_DOUBLE_EQ(d.p90, 900);
  EXPECT_DOUBLE_EQ(d.p99, 990);
  EXPECT_DOUBLE_EQ(d.p999, 999);
  EXPECT_DOUBLE_EQ(d.max, 1000);
  EXPECT_DOUBLE_EQ(d.mean, 500.5);
  EXPECT_EQ(Distribution::of({}).count, 0u);
}

}  // namespace
}  // namespace kudaku::latency
