// BodyTopology is reliable + transient-local: a viewer that joins after the server published
// the scene still receives every body's topology, and disposed bodies are not replayed as data.
#include "fixture.hpp"

#include <gtest/gtest.h>

#include <map>
#include <set>
#include <string>

namespace kudaku::dds::test {
namespace {

void make_body(kudaku_BodyTopology& t, uint32_t body_id, uint32_t generation, uint32_t springs) {
  free_contents(t);
  t.body_id = body_id;
  t.generation = generation;
  t.name = dds_string_dup(("body-" + std::to_string(body_id)).c_str());
  t.is_tool = body_id == 1;
  t.mass_count = springs + 1;
  t.spacing = 0.01;
  resize(t.springs, springs);
  resize(t.rest_lengths, springs);
  for (uint32_t i = 0; i < springs; ++i) {
    t.springs._buffer[i] = {i, i + 1};
    t.rest_lengths._buffer[i] = 0.01;
  }
}

// Takes topology until `want` bodies have been seen (or the timeout); returns name per body id
// and checks each body's content as it comes.
std::map<uint32_t, std::string> collect(Reader<kudaku_BodyTopology>& reader, std::size_t want) {
  std::map<uint32_t, std::string> seen;
  (void)take_until(
      reader,
      [&] {
        EXPECT_GE(reader.take_latest_per_key(), 0);
        for (const kudaku_BodyTopology& t : reader.latest()) {
          EXPECT_EQ(t.generation, 3u);
          EXPECT_EQ(t.springs._length, t.body_id * 10);
          EXPECT_EQ(t.rest_lengths._length, t.body_id * 10);
          EXPECT_EQ(t.is_tool, t.body_id == 1);
          seen[t.body_id] = t.name;
        }
        return seen.size() >= want;
      },
      kWaitTimeout);
  return seen;
}

TEST(DdsTopology, LateJoiningReaderReceivesEveryBody) {
  LoopbackDomain net(TestDomain::kLateJoinerTopology);
  const Topic<kudaku_BodyTopology> server_topic(net.participant);
  Writer<kudaku_BodyTopology> writer(server_topic);
  Sample<kudaku_BodyTopology> body;
  for (uint32_t id = 1; id <= 3; ++id) {
    make_body(*body, id, /*generation=*/3, /*springs=*/id * 10);
    ASSERT_EQ(writer.write(*body), DDS_RETCODE_OK);
  }
  // A re-publication of a body replaces the old one (keep-last-1 per instance).
  make_body(*body, 2, 3, 20);
  ASSERT_EQ(writer.write(*body), DDS_RETCODE_OK);

  // The viewer starts only now, in its own participant.
  Participant viewer(net.domain);
  const Topic<kudaku_BodyTopology> viewer_topic(viewer);
  Reader<kudaku_BodyTopology> reader(viewer_topic);
  ASSERT_TRUE(reader.wait_for_writers(1, kWaitTimeout));

  const auto seen = collect(reader, 3);
  const std::map<uint32_t, std::string> expected{{1, "body-1"}, {2, "body-2"}, {3, "body-3"}};
  EXPECT_EQ(seen, expected);
}

TEST(DdsTopology, DisposedBodyIsNotReplayedToLateJoiners) {
  LoopbackDomain net(TestDomain::kLateJoinerDispose);
  const Topic<kudaku_BodyTopology> server_topic(net.participant);
  Writer<kudaku_BodyTopology> writer(server_topic);
  Sample<kudaku_BodyTopology> body;
  for (uint32_t id = 1; id <= 3; ++id) {
    make_body(*body, id, 3, id * 10);
    ASSERT_EQ(writer.write(*body), DDS_RETCODE_OK);
  }
  // A reload removed body 2.
  kudaku_BodyTopology key{};
  key.body_id = 2;
  ASSERT_EQ(writer.dispose(key), DDS_RETCODE_OK);

  Participant viewer(net.domain);
  const Topic<kudaku_BodyTopology> viewer_topic(viewer);
  Reader<kudaku_BodyTopology> reader(viewer_topic);
  ASSERT_TRUE(reader.wait_for_writers(1, kWaitTimeout));

  // Bodies 1 and 3 arrive; the history of body 2 holds only its dispose, which carries no data.
  const auto seen = collect(reader, 2);
  const std::map<uint32_t, std::string> expected{{1, "body-1"}, {3, "body-3"}};
  EXPECT_EQ(seen, expected);
}

}  // namespace
}  // namespace kudaku::dds::test
