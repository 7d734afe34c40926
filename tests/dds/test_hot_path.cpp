// What the 1 kHz loop calls must not touch the heap in steady state. The AllocProbe counts the
// calling thread's malloc/calloc/realloc/free (alloc_probe.hpp).
//
// "Steady state": after a warm-up in which every instance has been seen once and every buffer
// has reached its size. Run with KUDAKU_ALLOC_PROBE_TRACE=1 to see the stack of each heap call. The first sample of a new key does allocate (Cyclone creates the
// instance), which is why the server warms up in its init phase.
#include "alloc_probe.hpp"
#include "fixture.hpp"

#include <dds/ddsi/ddsi_serdata.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <optional>

namespace kudaku::dds::test {
namespace {

constexpr int kTools = 4;
constexpr int kWarmup = 200;
constexpr int kRounds = 2000;

// Cyclone's internal pools (serialisation buffers, message buffers) are freelists guarded by
// try-locks; when another Cyclone thread holds the lock, the caller falls back to malloc once.
// That is rare (under 4 busy loops on 2 cores: at most 1 in 2000 calls) but real, so the check
// is "no heap call per call", with a small budget for those fallbacks, not "never".
constexpr uint64_t kFallbackBudget = kRounds / 500;

void expect_heap_free(const AllocCounts& c, const char* what) {
  EXPECT_LE(c.allocations, kFallbackBudget) << what;
  EXPECT_LE(c.frees, kFallbackBudget) << what;
}

void report(const char* what, const AllocCounts& c, int calls) {
  std::printf("[alloc] %-46s %6d calls: %llu allocations, %llu frees\n", what, calls,
              static_cast<unsigned long long>(c.allocations),
              static_cast<unsigned long long>(c.frees));
  std::fflush(stdout);  // keep the order with KUDAKU_ALLOC_PROBE_TRACE's stderr output
  ::testing::Test::RecordProperty(std::string(what) + ".allocations",
                                  std::to_string(c.allocations));
  ::testing::Test::RecordProperty(std::string(what) + ".frees", std::to_string(c.frees));
}

kudaku_ToolCommand command(uint32_t tool, uint64_t seq) {
  kudaku_ToolCommand c{};
  c.tool_id = tool;
  c.seq = seq;
  c.orientation[0] = 1.0;
  c.engaged = true;
  return c;
}

// The server's input side: take the newest command of each tool, every tick.
TEST(DdsHotPath, TakeLatestPerKeyOfCommandsDoesNotTouchTheHeap) {
  LoopbackDomain net(TestDomain::kHotPathFixed);
  Participant client(net.domain);
  const Topic<kudaku_ToolCommand> server_topic(net.participant);
  const Topic<kudaku_ToolCommand> client_topic(client);
  Reader<kudaku_ToolCommand> reader(server_topic);
  Writer<kudaku_ToolCommand> writer(client_topic);
  ASSERT_TRUE(writer.wait_for_readers(1, kWaitTimeout));

  uint64_t seq = 0;
  auto publish_all = [&] {
    ++seq;
    for (uint32_t t = 1; t <= kTools; ++t) ASSERT_EQ(writer.write(command(t, seq)), 0);
  };
  for (int i = 0; i < kWarmup; ++i) {
    publish_all();
    ASSERT_GE(reader.take_latest_per_key(), 0);
  }

  AllocCounts total;
  AllocCounts status_total;
  int taken = 0;
  for (int i = 0; i < kRounds; ++i) {
    publish_all();
    {
      AllocProbe probe;
      const dds_return_t n = reader.take_latest_per_key();
      const AllocCounts c = probe.counts();
      ASSERT_GE(n, 0);
      taken += n;
      total.allocations += c.allocations;
      total.frees += c.frees;
    }
    {
      // The tick also polls the deadline status (a cheap copy under the reader's lock).
      AllocProbe probe;
      dds_requested_deadline_missed_status_t st;
      ASSERT_EQ(reader.requested_deadline_missed(st), DDS_RETCODE_OK);
      status_total.allocations += probe.counts().allocations;
      status_total.frees += probe.counts().frees;
    }
  }
  report("take_latest_per_key(ToolCommand)", total, kRounds);
  report("requested_deadline_missed(ToolCommand)", status_total, kRounds);
  EXPECT_EQ(taken, kRounds * kTools) << "local delivery should leave every command to take";
  expect_heap_free(total, "take_latest_per_key");
  expect_heap_free(status_total, "requested_deadline_missed");
}

// Viewer side: BodyState with sequences, taken into buffers that already have the size. No
// allocation; but Cyclone's serialised copy of a sample this large does not come from its pool,
// so the take that drops the last reference to it frees it: one free() per sample taken.
TEST(DdsHotPath, TakeOfBodyStateReusesSequenceBuffers) {
  LoopbackDomain net(TestDomain::kHotPathSequences);
  const Topic<kudaku_BodyState> topic(net.participant);
  Writer<kudaku_BodyState> writer(topic);
  Reader<kudaku_BodyState> reader(topic);
  ASSERT_TRUE(writer.wait_for_readers(1, kWaitTimeout));

  constexpr uint32_t kMasses = 1000;
  constexpr uint32_t kSprings = 5000;
  Sample<kudaku_BodyState> state;
  state->body_id = 1;
  resize(state->positions, kMasses);
  resize(state->spring_state, kSprings);
  Sample<kudaku_BodyState> out;

  for (int i = 0; i < kWarmup; ++i) {
    state->tick = static_cast<uint64_t>(i);
    ASSERT_EQ(writer.write(*state), 0);
    ASSERT_GE(reader.take_latest(*out), 0);
  }
  AllocCounts total;
  int taken = 0;
  for (int i = 0; i < kRounds; ++i) {
    state->tick = static_cast<uint64_t>(kWarmup + i);
    ASSERT_EQ(writer.write(*state), 0);
    AllocProbe probe;
    const dds_return_t n = reader.take_latest(*out);
    const AllocCounts c = probe.counts();
    ASSERT_GE(n, 0);
    taken += n;
    total.allocations += c.allocations;
    total.frees += c.frees;
  }
  report("take_latest(BodyState, 1000 masses)", total, kRounds);
  EXPECT_EQ(taken, kRounds);
  EXPECT_EQ(out->positions._length, kMasses);
  EXPECT_LE(total.allocations, kFallbackBudget);
  EXPECT_LE(total.frees, static_cast<uint64_t>(taken) + kFallbackBudget);
}

// The output side: what dds_write costs in heap calls. The 1 kHz types are serialised into
// Cyclone's pooled buffers: no heap call, whether the reader is in this process (local delivery
// runs in the writer's thread) or there is none. SimProfile and BodyState are too large for the
// pool: each write mallocs a serialisation buffer (reallocs while it grows) and frees it.
// Reported here; docs/protocol.md says where they are written from because of it. (The
// remote-reader case is in test_loopback_process.cpp.)
TEST(DdsHotPath, WriteHeapUseIsMeasured) {
  LoopbackDomain net(TestDomain::kHotPathWrite);
  const Topic<kudaku_ToolFeedback> fb_topic(net.participant);
  const Topic<kudaku_SimStatus> status_topic(net.participant);
  const Topic<kudaku_SimProfile> profile_topic(net.participant);
  const Topic<kudaku_BodyState> state_topic(net.participant);
  const Topic<kudaku_ToolInput> input_topic(net.participant);
  Writer<kudaku_ToolFeedback> fb_writer(fb_topic);
  Writer<kudaku_ToolInput> input_writer(input_topic);
  Writer<kudaku_SimStatus> status_writer(status_topic);
  Writer<kudaku_SimProfile> profile_writer(profile_topic);
  Writer<kudaku_BodyState> state_writer(state_topic);

  kudaku_ToolFeedback fb{};
  kudaku_SimStatus status{};
  kudaku_SimProfile profile{};
  Sample<kudaku_BodyState> state;
  state->body_id = 1;
  resize(state->positions, 1000);
  resize(state->spring_state, 5000);
  std::optional<Reader<kudaku_SimStatus>> status_reader;
  kudaku_SimStatus status_out{};

  auto measure = [&](const char* what, auto&& write_once) {
    for (int i = 0; i < kWarmup; ++i) write_once();
    AllocCounts total;
    for (int i = 0; i < kRounds; ++i) {
      AllocProbe probe;
      write_once();
      const AllocCounts c = probe.counts();
      total.allocations += c.allocations;
      total.frees += c.frees;
      if (status_reader) (void)status_reader->take_latest(status_out);  // unprobed
    }
    report(what, total, kRounds);
    return total;
  };
  auto write_status = [&] {
    ++status.tick;
    ASSERT_EQ(status_writer.write(status), 0);
  };

  const AllocCounts keyed = measure("write(ToolFeedback x4 tools), no reader", [&] {
    ++fb.tick;
    for (uint32_t t = 1; t <= kTools; ++t) {
      fb.tool_id = t;
      ASSERT_EQ(fb_writer.write(fb), 0);
    }
  });
  kudaku_ToolInput input{};
  input.orientation[0] = 1.0;
  for (uint32_t t = 1; t <= kTools; ++t) {  // as the server does: instances registered up front
    input.tool_id = t;
    input_writer.register_instance(input);
  }
  const AllocCounts inputs = measure("write(ToolInput x4 tools), no reader", [&] {
    ++input.tick;
    for (uint32_t t = 1; t <= kTools; ++t) {
      input.tool_id = t;
      ASSERT_EQ(input_writer.write(input), 0);
    }
  });
  // Keyless and unread: zero only because Writer registers the single instance (writer.hpp).
  const AllocCounts keyless = measure("write(SimStatus), no reader", write_status);
  status_reader.emplace(status_topic);
  ASSERT_TRUE(status_writer.wait_for_readers(1, kWaitTimeout));
  const AllocCounts local = measure("write(SimStatus), local reader", write_status);
  const AllocCounts profile_cost = measure("write(SimProfile), no reader", [&] {
    ++profile.end_tick;
    ASSERT_EQ(profile_writer.write(profile), 0);
  });
  const AllocCounts big = measure("write(BodyState 1000 masses), no reader", [&] {
    ++state->tick;
    ASSERT_EQ(state_writer.write(*state), 0);
  });

  expect_heap_free(keyed, "ToolFeedback");
  expect_heap_free(inputs, "ToolInput");
  expect_heap_free(keyless, "SimStatus, no reader");
  expect_heap_free(local, "SimStatus, local reader");
  // If these become zero, Cyclone changed: update docs/protocol.md, "Real-time use".
  EXPECT_GT(profile_cost.allocations, 0u);
  EXPECT_GT(big.allocations, 0u);

  // A received sample's buffer is sized to fit it and returns to the pool the tick's writes draw
  // from: the sample the server receives at 1 kHz (ToolCommand) must fill the pool's smallest
  // buffer (128 bytes with the header), and what the tick writes must fit in it.
  const Topic<kudaku_ToolCommand> cmd_topic(net.participant);
  Writer<kudaku_ToolCommand> cmd_writer(cmd_topic);
  auto serialised_size = [&](auto& writer, const auto& topic, const auto& sample) -> uint32_t {
    dds_entity_t rd = dds_create_reader(net.participant.handle(), topic.handle(), nullptr, nullptr);
    EXPECT_GT(rd, 0);
    (void)dds_set_status_mask(rd, 0);
    const dds_time_t deadline = dds_time() + kWaitTimeout;
    dds_publication_matched_status_t m{};
    while (dds_time() < deadline &&
           (dds_get_publication_matched_status(writer.handle(), &m) != 0 || m.current_count < 1))
      dds_sleepfor(DDS_MSECS(1));
    EXPECT_EQ(writer.write(sample), 0);
    ddsi_serdata* sd = nullptr;
    dds_sample_info_t info{};
    uint32_t size = 0;
    for (int i = 0; i < 1000 && size == 0; ++i) {
      if (dds_takecdr(rd, &sd, 1, &info, DDS_ANY_STATE) == 1) {
        if (info.valid_data) size = ddsi_serdata_size(sd);
        ddsi_serdata_unref(sd);
      } else {
        dds_sleepfor(DDS_MSECS(1));
      }
    }
    (void)dds_delete(rd);
    return size;
  };
  kudaku_ToolCommand cmd{};
  cmd.orientation[0] = 1;
  const uint32_t cmd_size = serialised_size(cmd_writer, cmd_topic, cmd);
  const uint32_t fb_size = serialised_size(fb_writer, fb_topic, fb);
  const uint32_t status_size = serialised_size(status_writer, status_topic, status);
  std::printf("serialised sizes with the 4-byte header: ToolCommand %u, ToolFeedback %u, "
              "SimStatus %u bytes\n", cmd_size, fb_size, status_size);
  EXPECT_EQ(cmd_size, 128u);
  EXPECT_GT(fb_size, 0u);
  EXPECT_LE(fb_size, cmd_size);
  EXPECT_GT(status_size, 0u);
  EXPECT_LE(status_size, cmd_size);
}

}  // namespace
}  // namespace kudaku::dds::test
