// dds::decode_cdr against bytes Cyclone itself serialised (dds_stream_write): fixed-size @final
// samples in XCDR1, @appendable samples with strings and sequences in XCDR2, both byte orders'
// headers, and malformed input refused with a reason instead of read.
#include <gtest/gtest.h>

#include <dds/ddsi/ddsi_cdrstream.h>

#include <cstring>
#include <vector>

#include "dds/cdr.hpp"

namespace {

using namespace kudaku;

// Encapsulation header (big-endian identifier, two option bytes) + body as Cyclone writes it.
template <dds::TopicType T>
std::vector<std::uint8_t> encode(const T& sample, std::uint32_t xcdr) {
  dds_ostream_t os;
  dds_ostream_init(&os, 0, xcdr);
  dds_stream_write(&os, reinterpret_cast<const char*>(&sample),
                   dds::TopicTraits<T>::descriptor->m_ops);
  const std::uint8_t id = xcdr == 1 ? 0x01 : 0x09;  // CDR_LE / D_CDR2_LE (little-endian host)
  std::vector<std::uint8_t> out = {0x00, id, 0x00, 0x00};
  out.insert(out.end(), os.m_buffer, os.m_buffer + os.m_index);
  dds_ostream_fini(&os);
  return out;
}

TEST(DecodeCdr, FixedSizeStatusRoundTrips) {
  kudaku_SimStatus s{};
  s.tick = 123456;
  s.generation = 3;
  s.run_state = kudaku_RUN_STATE_PAUSED;
  s.state_hash = 0x9e50986897afdefaull;
  s.wake_lateness_ns = -5;
  const auto bytes = encode(s, 1);
  dds::Sample<kudaku_SimStatus> out;
  std::string error;
  ASSERT_TRUE(dds::decode(bytes, out, error)) << error;
  EXPECT_EQ(out->tick, 123456u);
  EXPECT_EQ(out->generation, 3u);
  EXPECT_EQ(out->run_state, kudaku_RUN_STATE_PAUSED);
  EXPECT_EQ(out->state_hash, 0x9e50986897afdefaull);
  EXPECT_EQ(out->wake_lateness_ns, -5);
}

TEST(DecodeCdr, ToolInputDoublesAreExact) {
  kudaku_ToolInput in{};
  in.tool_id = 1;
  in.tick = 77;
  in.position[0] = 0.1 + 0.2;  // not representable in fewer bits
  in.position[2] = -1e-300;
  in.orientation[0] = 1.0 / 3.0;
  in.engaged = true;
  const auto bytes = encode(in, 1);
  dds::Sample<kudaku_ToolInput> out;
  std::string error;
  ASSERT_TRUE(dds::decode(bytes, out, error)) << error;
  EXPECT_EQ(std::memcmp(out->position, in.position, sizeof in.position), 0);
  EXPECT_EQ(std::memcmp(out->orientation, in.orientation, sizeof in.orientation), 0);
  EXPECT_TRUE(out->engaged);
}

TEST(DecodeCdr, AppendableSceneInfoWithStringsAndSequences) {
  kudaku_SceneInfo info{};
  info.generation = 2;
  info.protocol_version = kudaku_PROTOCOL_VERSION;
  info.server_version = const_cast<char*>("0.1.0");
  info.scene_path = const_cast<char*>("config/scenes/poke.yaml");
  info.scene_yaml = const_cast<char*>("name: poke\nbodies: []\n");
  char* overrides[] = {const_cast<char*>("dt=0.001"), const_cast<char*>("a.b=[1, 2]")};
  info.overrides._buffer = overrides;
  info.overrides._length = info.overrides._maximum = 2;
  info.dt = 0.001;
  const auto bytes = encode(info, 2);
  dds::Sample<kudaku_SceneInfo> out;
  std::string error;
  ASSERT_TRUE(dds::decode(bytes, out, error)) << error;
  EXPECT_EQ(out->generation, 2u);
  EXPECT_STREQ(out->scene_path, "config/scenes/poke.yaml");
  EXPECT_STREQ(out->scene_yaml, "name: poke\nbodies: []\n");
  ASSERT_EQ(out->overrides._length, 2u);
  EXPECT_STREQ(out->overrides._buffer[1], "a.b=[1, 2]");
  EXPECT_EQ(out->dt, 0.001);
}

TEST(DecodeCdr, MalformedInputIsRefused) {
  kudaku_SceneInfo info{};
  info.scene_yaml = const_cast<char*>("a fairly long text so that cutting it matters");
  auto bytes = encode(info, 2);
  dds::Sample<kudaku_SceneInfo> out;
  std::string error;
  EXPECT_FALSE(dds::decode(std::span(bytes.data(), 3), out, error));
  EXPECT_NE(error.find("header"), std::string::npos) << error;
  // Cut in the middle of the string: its length now runs past the end.
  EXPECT_FALSE(dds::decode(std::span(bytes.data(), bytes.size() - 10), out, error));
  EXPECT_NE(error.find("malformed"), std::string::npos) << error;
  auto bad_id = bytes;
  bad_id[1] = 0x05;
  EXPECT_FALSE(dds::decode(bad_id, out, error));
  EXPECT_NE(error.find("0x0005"), std::string::npos) << error;
  EXPECT_EQ(out->scene_yaml, nullptr);  // untouched on failure
}

// Found by tests/fuzz/fuzz_cdr_records (regressions/fuzz_cdr_records): a message of the header
// alone reached Cyclone's normaliser with a null buffer (UBSan: nonnull argument).
TEST(DecodeCdr, AHeaderWithoutABodyIsRefused) {
  const std::uint8_t header_only[] = {0x00, 0x01, 0x00, 0x00};
  dds::Sample<kudaku_ToolFeedback> out;
  std::string error;
  EXPECT_FALSE(dds::decode(std::span<const std::uint8_t>(header_only), out, error));
  EXPECT_NE(error.find("no CDR body"), std::string::npos) << error;
}

// Found by tests/fuzz/fuzz_cdr_records (regressions/fuzz_cdr_records/loopstats-short-dheader):
// a LoopStats whose DHEADER (0) leaves its members out passes Cyclone 0.10.2's normaliser, and its
// dds_stream_read then abort()s on the missing nested @appendable DurationHistogram. Refused
// with the reason; a whole LoopStats still decodes.
TEST(DecodeCdr, AnAppendableSampleWithoutAllItsMembersIsRefusedNotAnAbort) {
  std::string error;
  dds::Sample<kudaku_LoopStats> out;
  const std::uint8_t found[] = {0x00, 0x09, 0x01, 0x2c, 0x00, 0x00, 0x00,
                                0x00, 0x00, 0x00, 0x00, 0x80, 0xcb, 0x00};
  EXPECT_FALSE(dds::decode(std::span<const std::uint8_t>(found), out, error));
  EXPECT_NE(error.find("LoopStats: its DHEADER (0 bytes) leaves members of the type out"), std::string::npos)
      << error;
  const std::uint8_t empty_body[] = {0x00, 0x09, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
  EXPECT_FALSE(dds::decode(std::span<const std::uint8_t>(empty_body), out, error));

  kudaku_LoopStats whole{};
  whole.loop_ticks = 77;
  whole.wake_lateness.count = 5;
  whole.drops.write_failures = 3;
  auto bytes = encode(whole, 2);
  ASSERT_TRUE(dds::decode(bytes, out, error)) << error;
  EXPECT_EQ(out->loop_ticks, 77u);
  EXPECT_EQ(out->wake_lateness.count, 5u);
  EXPECT_EQ(out->drops.write_failures, 3u);

  // The same sample with its DHEADER cut after one of the scalars before the first histogram
  // (loop_ticks 8, world_tick 8, generation 4, period_ns, overruns, skipped_slots 8 each; XCDR2
  // aligns 8-byte values to 4): the normaliser accepts it, decode_cdr does not.
  std::uint32_t dheader = 0;
  std::memcpy(&dheader, bytes.data() + 4, 4);
  ASSERT_GT(dheader, 44u);
  for (const std::uint32_t cut : {8u, 16u, 20u, 28u, 44u}) {
    auto shorter = bytes;
    std::memcpy(shorter.data() + 4, &cut, 4);
    dds::Sample<kudaku_LoopStats> s;
    EXPECT_FALSE(dds::decode(shorter, s, error)) << cut;
    EXPECT_NE(error.find("leaves members of the type out"), std::string::npos) << cut << ": " << error;
  }

  // Other @appendable topics alike: a SimControlRequest of its DHEADER alone.
  const std::uint8_t request[] = {0x00, 0x09, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
  dds::Sample<kudaku_SimControlRequest> r;
  EXPECT_FALSE(dds::decode(std::span<const std::uint8_t>(request), r, error));
  EXPECT_NE(error.find("SimControlRequest: its DHEADER (0 bytes)"), std::string::npos) << error;
}

}  // namespace
