// ViewerModel: which bodies are drawn across generations and server restarts.
#include "viewer/viewer_model.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace {

using kudaku::viewer::ViewerModel;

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
  State(uint32_t id, uint32_t gen) {
    st.body_id = id;
    st.generation = gen;
    st.positions._buffer = p.data();
    st.positions._length = st.positions._maximum = 3;
    st.spring_state._buffer = s.data();
    st.spring_state._length = st.spring_state._maximum = 2;
  }
};

kudaku_SimStatus status(uint32_t gen) {
  kudaku_SimStatus s{};
  s.generation = gen;
  s.run_state = kudaku_RUN_STATE_RUNNING;
  return s;
}

TEST(ViewerModel, DrawsTheCurrentGenerationOnly) {
  ViewerModel m;
  m.set_topology_matched(true);
  m.apply_topology(Topo(0, 1).t);
  m.apply_topology(Topo(1, 1).t);
  EXPECT_TRUE(m.apply_state(State(0, 1).st));
  EXPECT_TRUE(m.apply_state(State(1, 1).st));
  EXPECT_FALSE(m.apply_state(State(0, 2).st));  // not announced yet
  m.apply_status(status(1), 0);
  EXPECT_EQ(m.drawable(0).size(), 2u);
  // Reload: only body 0 remains in generation 2.
  m.apply_topology(Topo(0, 2).t);
  EXPECT_TRUE(m.apply_state(State(0, 2).st));
  m.apply_status(status(2), 0);
  ASSERT_EQ(m.drawable(0).size(), 1u);
  EXPECT_EQ(m.drawable(0)[0]->id, 0u);
}

TEST(ViewerModel, ServerRestartWithTheSameGeneration) {
  ViewerModel m;
  m.set_topology_matched(true);
  m.apply_topology(Topo(0, 0).t);
  m.apply_topology(Topo(1, 0).t);
  m.apply_state(State(0, 0).st);
  m.apply_state(State(1, 0).st);
  m.apply_status(status(0), 0);
  EXPECT_TRUE(m.server_live(0));
  m.server_lost();
  m.set_topology_matched(false);
  EXPECT_FALSE(m.server_live(0));
  EXPECT_EQ(m.drawable(0).size(), 2u);  // last picture, dimmed
  // A new server counts generations from 0 again and has body 0 only.
  m.set_topology_matched(true);
  m.apply_topology(Topo(0, 0).t);
  m.apply_state(State(0, 0).st);
  m.apply_status(status(0), 0);
  ASSERT_EQ(m.drawable(0).size(), 1u);
  EXPECT_EQ(m.drawable(0)[0]->id, 0u);
}

TEST(ViewerModel, SilentServerIsNotLive) {
  ViewerModel m;
  m.set_topology_matched(true);
  m.apply_status(status(0), 0);
  EXPECT_TRUE(m.server_live(500'000'000));
  EXPECT_FALSE(m.server_live(1'500'000'000));
}

TEST(ViewerModel, StateOfWrongSizeIsDropped) {
  ViewerModel m;
  m.apply_topology(Topo(0, 0).t);
  State s(0, 0);
  s.st.positions._length = 2;
  EXPECT_FALSE(m.apply_state(s.st));
  EXPECT_EQ(m.dropped_states(), 1u);
}

TEST(ViewerModel, NamesEveryOutcomeTheServerSends) {
  using kudaku::viewer::outcome_name;
  EXPECT_STREQ(outcome_name(kudaku_OUTCOME_STABILITY), "stability");
  EXPECT_STREQ(outcome_name(kudaku_OUTCOME_CRACK), "crack");
  EXPECT_STREQ(outcome_name(kudaku_OUTCOME_CRUSH), "crush");
  EXPECT_STREQ(outcome_name(kudaku_OUTCOME_DISUNION), "disunion");
  EXPECT_STREQ(outcome_name(kudaku_OUTCOME_SMASH), "smash");
  EXPECT_STREQ(outcome_name(kudaku_OUTCOME_DENT), "dent");
  EXPECT_STREQ(outcome_name(200), "?");  // a value of a newer server: shown as unknown
}

}  // namespace
