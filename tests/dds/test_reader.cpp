// Reader<T>: newest per key, newest overall, capacity overflow, waiting, deadline status.
#include "fixture.hpp"

#include <gtest/gtest.h>

#include <map>

namespace kudaku::dds::test {
namespace {

kudaku_ToolCommand command(uint32_t tool, uint64_t seq) {
  kudaku_ToolCommand c{};
  c.tool_id = tool;
  c.seq = seq;
  c.orientation[0] = 1.0;
  c.engaged = true;
  return c;
}

// Waits, without taking, until `reader` holds `count` samples (read with a loan and returned).
bool wait_for_samples(dds_entity_t reader, int count, dds_duration_t timeout) {
  const dds_time_t deadline = dds_time() + timeout;
  while (dds_time() < deadline) {
    void* buf[16] = {};
    dds_sample_info_t info[16];
    const dds_return_t n = dds_read(reader, buf, info, 16, 16);
    if (n > 0) (void)dds_return_loan(reader, buf, n);
    if (n >= count) return true;
    if (n < 0) return false;
  }
  return false;
}

// Takes until every tool in `expected` has been seen with its expected seq, recording the
// newest seq taken per tool; fails on timeout.
void expect_newest_per_tool(Reader<kudaku_ToolCommand>& reader,
                            const std::map<uint32_t, uint64_t>& expected) {
  std::map<uint32_t, uint64_t> newest;
  const bool complete = take_until(
      reader,
      [&] {
        const dds_return_t n = reader.take_latest_per_key();
        EXPECT_GE(n, 0);
        for (const kudaku_ToolCommand& c : reader.latest()) {
          EXPECT_EQ(newest.count(c.tool_id), 0u) << "tool " << c.tool_id << " returned twice";
          newest[c.tool_id] = c.seq;
        }
        return newest.size() >= expected.size();
      },
      kWaitTimeout);
  ASSERT_TRUE(complete);
  EXPECT_EQ(newest, expected);
}

// A reader whose history keeps several samples per tool, so that one take returns old and new
// samples of the same key and take_latest_per_key has to pick.
TEST(DdsReader, TakeLatestPerKeyKeepsNewestOfEachTool) {
  LoopbackDomain net(TestDomain::kTakeLatestPerKey);
  const Topic<kudaku_ToolCommand> topic(net.participant);
  Writer<kudaku_ToolCommand> writer(topic);
  Reader<kudaku_ToolCommand> reader(topic, preset_qos(QosPreset::kCommand).keep_last(8));
  ASSERT_TRUE(writer.wait_for_readers(1, kWaitTimeout));

  for (uint64_t seq = 1; seq <= 5; ++seq) ASSERT_EQ(writer.write(command(1, seq)), 0);
  for (uint64_t seq = 1; seq <= 3; ++seq) ASSERT_EQ(writer.write(command(2, seq)), 0);
  ASSERT_EQ(writer.write(command(3, 1)), 0);

  expect_newest_per_tool(reader, {{1, 5}, {2, 3}, {3, 1}});
  // Everything was taken: nothing is left over for the next tick.
  EXPECT_EQ(reader.take_latest_per_key(), 0);
  EXPECT_EQ(reader.dropped_instances(), 0u);
}

TEST(DdsReader, TakeLatestPerKeyWithThePreset) {
  LoopbackDomain net(TestDomain::kTakeLatestPerKeyPreset);
  const Topic<kudaku_ToolCommand> topic(net.participant);
  Writer<kudaku_ToolCommand> writer(topic);
  Reader<kudaku_ToolCommand> reader(topic);
  ASSERT_TRUE(writer.wait_for_readers(1, kWaitTimeout));

  for (uint64_t seq = 1; seq <= 4; ++seq) {
    ASSERT_EQ(writer.write(command(10, seq)), 0);
    ASSERT_EQ(writer.write(command(20, seq * 100)), 0);
  }
  expect_newest_per_tool(reader, {{10, 4}, {20, 400}});
}

TEST(DdsReader, TakeLatestOfKeylessTopicIsTheNewestSample) {
  LoopbackDomain net(TestDomain::kTakeLatestKeyless);
  const Topic<kudaku_SimStatus> topic(net.participant);
  Writer<kudaku_SimStatus> writer(topic);
  Reader<kudaku_SimStatus> reader(topic, preset_qos(QosPreset::kStream).keep_last(8));
  ASSERT_TRUE(writer.wait_for_readers(1, kWaitTimeout));

  for (uint64_t tick = 1; tick <= 5; ++tick) {
    kudaku_SimStatus s{};
    s.tick = tick;
    ASSERT_EQ(writer.write(s), 0);
  }
  kudaku_SimStatus out{};
  uint64_t newest = 0;
  ASSERT_TRUE(take_until(
      reader,
      [&] {
        if (reader.take_latest(out) == 1) newest = out.tick;
        return newest == 5;
      },
      kWaitTimeout));
  EXPECT_EQ(reader.take_latest(out), 0) << "older samples must have been taken with the newest";
}

TEST(DdsReader, TakeLatestWithoutDataLeavesOutputAlone) {
  LoopbackDomain net(TestDomain::kTakeLatestEmpty);
  const Topic<kudaku_ToolFeedback> topic(net.participant);
  Reader<kudaku_ToolFeedback> reader(topic);
  kudaku_ToolFeedback out{};
  out.tick = 1234;
  EXPECT_EQ(reader.take_latest(out), 0);
  EXPECT_EQ(out.tick, 1234u);
  EXPECT_EQ(reader.take_latest_per_key(), 0);
  EXPECT_TRUE(reader.latest().empty());
}

TEST(DdsReader, InstancesBeyondCapacityAreCountedAsDropped) {
  LoopbackDomain net(TestDomain::kCapacityOverflow);
  const Topic<kudaku_ToolCommand> topic(net.participant);
  Writer<kudaku_ToolCommand> writer(topic);
  Reader<kudaku_ToolCommand> reader(topic, /*capacity=*/2);
  ASSERT_TRUE(writer.wait_for_readers(1, kWaitTimeout));
  // Each tool is its own instance, so with keep-last-1 exactly four samples end up waiting;
  // take only once all four are there.
  for (uint32_t tool = 1; tool <= 4; ++tool) ASSERT_EQ(writer.write(command(tool, 1)), 0);
  ASSERT_TRUE(wait_for_samples(reader.handle(), 4, kWaitTimeout));

  EXPECT_EQ(reader.take_latest_per_key(), 2);
  EXPECT_EQ(reader.latest().size(), 2u);
  EXPECT_EQ(reader.dropped_instances(), 2u);
}

TEST(DdsReader, WaitTimesOutWithoutData) {
  LoopbackDomain net(TestDomain::kWaitTimeout);
  const Topic<kudaku_SimStatus> topic(net.participant);
  Reader<kudaku_SimStatus> reader(topic);
  const dds_time_t start = dds_time();
  EXPECT_EQ(reader.wait(DDS_MSECS(50)), 0);
  EXPECT_GE(dds_time() - start, DDS_MSECS(50));
}

// The server's ToolCommand reader requests kCommandDeadline; a tool that goes silent raises
// requested-deadline-missed for its instance.
TEST(DdsReader, SilentToolRaisesRequestedDeadlineMissed) {
  LoopbackDomain net(TestDomain::kRequestedDeadline);
  const Topic<kudaku_ToolCommand> topic(net.participant);
  Writer<kudaku_ToolCommand> writer(topic);
  Reader<kudaku_ToolCommand> reader(topic);
  ASSERT_TRUE(writer.wait_for_readers(1, kWaitTimeout));
  ASSERT_EQ(writer.write(command(5, 1)), 0);

  ASSERT_TRUE(wait_for_status(reader.handle(), DDS_REQUESTED_DEADLINE_MISSED_STATUS, kWaitTimeout));
  dds_requested_deadline_missed_status_t st{};
  ASSERT_EQ(reader.requested_deadline_missed(st), DDS_RETCODE_OK);
  EXPECT_GE(st.total_count, 1u);
  EXPECT_NE(st.last_instance_handle, 0u);
}

// The server's ToolFeedback writer offers kFeedbackDeadline; a stalled server shows up as
// offered-deadline-missed on its own writer.
TEST(DdsWriter, StalledFeedbackRaisesOfferedDeadlineMissed) {
  LoopbackDomain net(TestDomain::kOfferedDeadline);
  const Topic<kudaku_ToolFeedback> topic(net.participant);
  Writer<kudaku_ToolFeedback> writer(topic);
  kudaku_ToolFeedback fb{};
  fb.tool_id = 1;
  ASSERT_EQ(writer.write(fb), 0);

  ASSERT_TRUE(wait_for_status(writer.handle(), DDS_OFFERED_DEADLINE_MISSED_STATUS, kWaitTimeout));
  dds_offered_deadline_missed_status_t st{};
  ASSERT_EQ(writer.offered_deadline_missed(st), DDS_RETCODE_OK);
  EXPECT_GE(st.total_count, 1u);
}

}  // namespace
}  // namespace kudaku::dds::test
