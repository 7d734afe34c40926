// The QoS presets are what docs/protocol.md says, read back from live writers and readers.
#include "fixture.hpp"

#include <gtest/gtest.h>

namespace kudaku::dds::test {
namespace {

struct Expected {
  dds_reliability_kind_t reliability;
  dds_durability_kind_t durability;
  dds_history_kind_t history;
  int32_t depth;
  dds_duration_t deadline;
};

void expect_qos(dds_entity_t entity, const Expected& e, const char* what) {
  SCOPED_TRACE(what);
  const Qos q = Qos::of(entity);
  dds_reliability_kind_t rel{};
  dds_duration_t max_blocking = 0;
  ASSERT_TRUE(dds_qget_reliability(q.get(), &rel, &max_blocking));
  EXPECT_EQ(rel, e.reliability);
  if (rel == DDS_RELIABILITY_RELIABLE) {
    EXPECT_EQ(max_blocking, kReliableMaxBlocking);
  }

  dds_durability_kind_t dur{};
  ASSERT_TRUE(dds_qget_durability(q.get(), &dur));
  EXPECT_EQ(dur, e.durability);

  dds_history_kind_t hist{};
  int32_t depth = 0;
  ASSERT_TRUE(dds_qget_history(q.get(), &hist, &depth));
  EXPECT_EQ(hist, e.history);
  EXPECT_EQ(depth, e.depth);

  dds_duration_t deadline = 0;
  ASSERT_TRUE(dds_qget_deadline(q.get(), &deadline));
  EXPECT_EQ(deadline, e.deadline);
}

template <typename T>
void expect_topic_qos(const Participant& p, const Expected& e) {
  SCOPED_TRACE(TopicTraits<T>::name);
  const Topic<T> topic(p);
  const Writer<T> writer(topic);
  const Reader<T> reader(topic);
  expect_qos(writer.handle(), e, "writer");
  expect_qos(reader.handle(), e, "reader");
}

TEST(DdsQos, PresetsOfEveryTopicReadBackFromLiveEntities) {
  LoopbackDomain net(TestDomain::kQosPresets);
  const Participant& p = net.participant;
  constexpr auto BE = DDS_RELIABILITY_BEST_EFFORT;
  constexpr auto REL = DDS_RELIABILITY_RELIABLE;
  constexpr auto VOL = DDS_DURABILITY_VOLATILE;
  constexpr auto TL = DDS_DURABILITY_TRANSIENT_LOCAL;
  constexpr auto LAST = DDS_HISTORY_KEEP_LAST;

  expect_topic_qos<kudaku_ToolCommand>(p, {BE, VOL, LAST, 1, DDS_MSECS(20)});
  expect_topic_qos<kudaku_ToolFeedback>(p, {BE, VOL, LAST, 1, DDS_MSECS(5)});
  expect_topic_qos<kudaku_BodyState>(p, {BE, VOL, LAST, 1, DDS_INFINITY});
  expect_topic_qos<kudaku_SimStatus>(p, {BE, VOL, LAST, 1, DDS_INFINITY});
  expect_topic_qos<kudaku_SimProfile>(p, {BE, VOL, LAST, 1, DDS_INFINITY});
  expect_topic_qos<kudaku_BodyTopology>(p, {REL, TL, LAST, 1, DDS_INFINITY});
  expect_topic_qos<kudaku_SimControlRequest>(p, {REL, VOL, LAST, 32, DDS_INFINITY});
  expect_topic_qos<kudaku_SimControlReply>(p, {REL, VOL, LAST, 32, DDS_INFINITY});
}

TEST(DdsQos, CopiesAreIndependent) {
  Qos a = preset_qos(QosPreset::kCommand);
  Qos b = a;
  b.keep_last(8).reliable();
  dds_history_kind_t hist{};
  int32_t depth = 0;
  ASSERT_TRUE(dds_qget_history(a.get(), &hist, &depth));
  EXPECT_EQ(depth, 1);
  dds_reliability_kind_t rel{};
  dds_duration_t blocking = 0;
  ASSERT_TRUE(dds_qget_reliability(a.get(), &rel, &blocking));
  EXPECT_EQ(rel, DDS_RELIABILITY_BEST_EFFORT);
  ASSERT_TRUE(dds_qget_history(b.get(), &hist, &depth));
  EXPECT_EQ(depth, 8);
}

// Deadline is request-versus-offer: a tool client that does not offer the command deadline
// (plain Cyclone defaults: infinite) is refused by the server's reader instead of silently
// driving a tool at an unknown rate. docs/protocol.md, "ToolCommand".
TEST(DdsQos, CommandWriterWithoutDeadlineDoesNotMatchServerReader) {
  LoopbackDomain net(TestDomain::kQosIncompatibleDeadline);
  const Topic<kudaku_ToolCommand> server_topic(net.participant);
  Reader<kudaku_ToolCommand> server_reader(server_topic);
  // The client's own participant and topic, with Cyclone's defaults throughout (a writer
  // inherits unset policies from its topic, so the preset topic would lend it the deadline).
  const Participant client(net.domain);
  const Topic<kudaku_ToolCommand> client_topic(client, Qos().best_effort().keep_last(1));
  const Writer<kudaku_ToolCommand> sloppy_writer(client_topic, Qos());

  ASSERT_TRUE(wait_for_status(server_reader.handle(), DDS_REQUESTED_INCOMPATIBLE_QOS_STATUS,
                              kWaitTimeout));
  dds_requested_incompatible_qos_status_t st{};
  ASSERT_EQ(dds_get_requested_incompatible_qos_status(server_reader.handle(), &st), 0);
  EXPECT_GE(st.total_count, 1u);
  EXPECT_EQ(st.last_policy_id, DDS_DEADLINE_QOS_POLICY_ID);
  EXPECT_EQ(server_reader.matched_writers(), 0u);
}

}  // namespace
}  // namespace kudaku::dds::test
