// Collector: which ticks kudaku-snapshot draws, and when a tick counts as complete (the state of
// every body of the current generation, same tick).
#include "snapshot/collector.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

namespace {

using kudaku::snapshot::Collector;
using kudaku::snapshot::Plan;

struct Topo {
  std::vector<kudaku_SpringPair> springs{{0, 1}, {1, 2}};
  kudaku_BodyTopology t{};
  Topo(uint32_t id, uint32_t gen) {
    t.body_id = id;
    t.generation = gen;
    t.name = const_cast<char*>("b");
    t.mass_count = 3;
    t.springs._buffer = springs.data();
    t.springs._length = t.springs._maximum = 2;
  }
};

struct State {
  std::vector<kudaku_Point3f> p{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  std::vector<uint8_t> s{kudaku_SPRING_ELASTIC, kudaku_SPRING_YIELDED};
  kudaku_BodyState st{};
  State(uint32_t id, uint32_t gen, uint64_t tick) {
    st.body_id = id;
    st.generation = gen;
    st.tick = tick;
    st.positions._buffer = p.data();
    st.positions._length = st.positions._maximum = 3;
    st.spring_state._buffer = s.data();
    st.spring_state._length = st.spring_state._maximum = 2;
  }
};

Collector two_bodies(Plan plan, uint32_t gen = 1) {
  Collector c(std::move(plan));
  c.apply_topology(Topo(0, gen).t);
  c.apply_topology(Topo(1, gen).t);
  return c;
}

TEST(SnapshotCollector, EveryTicksWaitsForEveryBodyOfTheTick) {
  Collector c = two_bodies({.at_ticks = {}, .every_ticks = 10, .count = 2});
  // The first round seen (tick 10 here) is never used: a topology may still be on its way.
  EXPECT_FALSE(c.apply_state(State(0, 1, 10).st));
  EXPECT_FALSE(c.apply_state(State(1, 1, 10).st));
  EXPECT_FALSE(c.apply_state(State(0, 1, 15).st));  // not a multiple of 10
  EXPECT_FALSE(c.apply_state(State(0, 1, 20).st));
  const auto s20 = c.apply_state(State(1, 1, 20).st);
  ASSERT_TRUE(s20);
  EXPECT_EQ(s20->tick, 20u);
  EXPECT_EQ(s20->generation, 1u);
  ASSERT_EQ(s20->bodies.size(), 2u);
  EXPECT_EQ(s20->bodies[1].spring_state[1], kudaku_SPRING_YIELDED);
  EXPECT_FALSE(c.done());
  // Body 1's state of tick 30 was lost: tick 30 never completes, 40 does.
  EXPECT_FALSE(c.apply_state(State(0, 1, 30).st));
  EXPECT_FALSE(c.apply_state(State(0, 1, 40).st));
  const auto s40 = c.apply_state(State(1, 1, 40).st);
  ASSERT_TRUE(s40);
  EXPECT_EQ(s40->tick, 40u);
  EXPECT_TRUE(c.done());
  EXPECT_EQ(c.written(), 2u);
}

TEST(SnapshotCollector, AtTicksPastAndUnpublished) {
  Collector c = two_bodies({.at_ticks = {3, 25, 40}});
  EXPECT_FALSE(c.apply_state(State(0, 1, 10).st));
  ASSERT_EQ(c.past(), std::vector<uint64_t>{3});  // joined at tick 10
  EXPECT_FALSE(c.apply_state(State(1, 1, 10).st));
  EXPECT_FALSE(c.apply_state(State(0, 1, 20).st));
  EXPECT_FALSE(c.apply_state(State(1, 1, 20).st));  // 20 < 25: not wanted
  EXPECT_FALSE(c.apply_state(State(0, 1, 30).st));
  const auto s30 = c.apply_state(State(1, 1, 30).st);  // 25 is not published: the next is 30
  ASSERT_TRUE(s30);
  EXPECT_EQ(s30->requested, std::vector<uint64_t>{25});
  EXPECT_FALSE(c.done());
  EXPECT_EQ(c.pending_targets(), std::vector<uint64_t>{40});
  EXPECT_FALSE(c.apply_state(State(1, 1, 40).st));
  ASSERT_TRUE(c.apply_state(State(0, 1, 40).st));
  EXPECT_TRUE(c.done());
}

TEST(SnapshotCollector, GenerationsAndUnknownBodies) {
  Collector c = two_bodies({.at_ticks = {}, .every_ticks = 10, .count = 1});
  EXPECT_FALSE(c.apply_state(State(0, 2, 10).st));  // generation of no topology: dropped
  EXPECT_FALSE(c.seen_state());
  EXPECT_FALSE(c.apply_state(State(0, 1, 10).st));
  EXPECT_FALSE(c.apply_state(State(1, 1, 10).st));
  // Reload to generation 2 with body 0 only: ticks restart, body 1 (generation 1) is not needed.
  c.apply_topology(Topo(0, 2).t);
  EXPECT_FALSE(c.apply_state(State(1, 1, 20).st));  // stale
  EXPECT_FALSE(c.apply_state(State(0, 2, 0).st));
  EXPECT_EQ(c.last_generation(), 2u);
  const auto s = c.apply_state(State(0, 2, 10).st);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->tick, 10u);
  EXPECT_EQ(s->bodies.size(), 1u);
  EXPECT_TRUE(c.done());
}

TEST(SnapshotCollector, NeitherOptionTakesTheNextCompleteTick) {
  Collector c = two_bodies({});
  EXPECT_FALSE(c.apply_state(State(0, 1, 7).st));
  EXPECT_FALSE(c.apply_state(State(1, 1, 7).st));
  EXPECT_FALSE(c.apply_state(State(1, 1, 9).st));
  ASSERT_TRUE(c.apply_state(State(0, 1, 9).st));
  EXPECT_TRUE(c.done());
}

TEST(SnapshotCollector, Parsing) {
  using namespace kudaku::snapshot;
  EXPECT_EQ(parse_ticks("30,10,10"), (std::vector<uint64_t>{10, 30}));
  EXPECT_THROW(parse_ticks("1,,2"), std::invalid_argument);
  EXPECT_THROW(parse_ticks("-1"), std::invalid_argument);
  EXPECT_EQ(parse_size("320x240"), (std::pair<int, int>{320, 240}));
  EXPECT_THROW(parse_size("320"), std::invalid_argument);
  EXPECT_THROW(parse_size("8x8"), std::invalid_argument);
  EXPECT_EQ(parse_view("-45,30.5"), (std::pair<double, double>{-45, 30.5}));
  EXPECT_THROW(parse_view("10,95"), std::invalid_argument);
  EXPECT_THROW(parse_view("10"), std::invalid_argument);
}

}  // namespace
