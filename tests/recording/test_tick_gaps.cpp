// kudaku-record's tick-gap count (recorder/tick_gaps.hpp): the ticks missing from ToolInput
// (per tool) and SimStatus, from samples serialised by Cyclone itself.
#include <gtest/gtest.h>

#include <dds/ddsi/ddsi_cdrstream.h>

#include <cstdint>
#include <vector>

#include "recorder/tick_gaps.hpp"

namespace {

using kudaku::recorder::TickGaps;

template <kudaku::dds::TopicType T>
std::vector<std::uint8_t> encode(const T& sample) {
  dds_ostream_t os;
  dds_ostream_init(&os, 0, 1);  // XCDR1: @final types
  dds_stream_write(&os, reinterpret_cast<const char*>(&sample),
                   kudaku::dds::TopicTraits<T>::descriptor->m_ops);
  std::vector<std::uint8_t> out = {0x00, 0x01, 0x00, 0x00};  // CDR_LE
  out.insert(out.end(), os.m_buffer, os.m_buffer + os.m_index);
  dds_ostream_fini(&os);
  return out;
}

std::vector<std::uint8_t> input(std::uint32_t tool, std::uint32_t generation, std::uint64_t tick) {
  kudaku_ToolInput in{};
  in.tool_id = tool;
  in.generation = generation;
  in.tick = tick;
  in.orientation[0] = 1;
  return encode(in);
}

std::vector<std::uint8_t> status(std::uint32_t generation, std::uint64_t tick) {
  kudaku_SimStatus s{};
  s.generation = generation;
  s.tick = tick;
  return encode(s);
}

TEST(TickGaps, CountsTheTicksMissingPerToolWithinAGeneration) {
  TickGaps g(kudaku_TOPIC_TOOL_INPUT);
  ASSERT_TRUE(g.tracked());
  EXPECT_EQ(g.on_sample(input(1, 0, 10)), 0u);  // the first sample of a tool: nothing before it
  EXPECT_EQ(g.on_sample(input(1, 0, 11)), 0u);
  EXPECT_EQ(g.on_sample(input(2, 0, 5)), 0u);   // another tool has its own count
  EXPECT_EQ(g.on_sample(input(1, 0, 14)), 2u);  // 12 and 13 missing
  EXPECT_EQ(g.on_sample(input(2, 0, 6)), 0u);
  EXPECT_EQ(g.on_sample(input(1, 0, 14)), 0u);  // a duplicate is not a gap
  EXPECT_EQ(g.on_sample(input(1, 0, 12)), 0u);  // nor an older one, and it does not move back
  EXPECT_EQ(g.on_sample(input(1, 0, 16)), 1u);  // 15
  EXPECT_EQ(g.on_sample(input(1, 1, 1)), 0u);   // reset: generation 1 starts at its tick 1
  EXPECT_EQ(g.on_sample(input(1, 1, 2)), 0u);
  EXPECT_EQ(g.on_sample(input(1, 1, 1002)), 999u);
}

TEST(TickGaps, CountsSimStatusAndIgnoresOtherTopicsAndBadBytes) {
  TickGaps s(kudaku_TOPIC_SIM_STATUS);
  ASSERT_TRUE(s.tracked());
  EXPECT_EQ(s.on_sample(status(3, 100)), 0u);
  EXPECT_EQ(s.on_sample(status(3, 105)), 4u);
  std::vector<std::uint8_t> cut = status(3, 110);
  cut.resize(10);
  EXPECT_EQ(s.on_sample(cut), 0u);               // does not decode: not counted, not kept
  EXPECT_EQ(s.on_sample(status(3, 106)), 0u);

  TickGaps other(kudaku_TOPIC_BODY_STATE);
  EXPECT_FALSE(other.tracked());
  EXPECT_EQ(other.on_sample(status(3, 200)), 0u);
}

TEST(TickGaps, AFloodOfToolIdsIsBounded) {
  TickGaps g(kudaku_TOPIC_TOOL_INPUT);
  for (std::uint32_t id = 0; id < 1000; ++id) EXPECT_EQ(g.on_sample(input(id, 0, 1)), 0u);
  EXPECT_EQ(g.on_sample(input(7, 0, 3)), 1u);      // among the first 256: tracked
  EXPECT_EQ(g.on_sample(input(900, 0, 3)), 0u);    // past the bound: not tracked
}

}  // namespace
