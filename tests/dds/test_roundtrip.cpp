// Every topic type of idl/kudaku.idl survives a write -> take between two participants with its
// values intact, sequences and strings included.
#include "fixture.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

namespace kudaku::dds::test {
namespace {

void set_text(char* dst, std::size_t size, const std::string& text) {
  ASSERT_LT(text.size(), size);
  std::memcpy(dst, text.c_str(), text.size() + 1);
}

// ---- fill: distinctive values in every field (no zeros, which a lost field would also give) ----

void fill(kudaku_ToolCommand& s) {
  s.tool_id = 7;
  s.seq = 0x1234'5678'9abc'def0ULL;
  s.client_time_ns = -42;  // any int64, sign included
  s.position[0] = 0.125;
  s.position[1] = -1.5e-3;
  s.position[2] = 3.0e2;
  const double h = std::sqrt(0.5);
  s.orientation[0] = h;
  s.orientation[1] = 0.0;
  s.orientation[2] = -h;
  s.orientation[3] = 0.0;
  s.engaged = true;
}

void fill(kudaku_ToolFeedback& s) {
  s.tool_id = 3;
  s.tick = 1'000'001;
  s.applied_seq = 999;
  s.applied_client_time_ns = 123'456'789'012;
  s.server_time_ns = 123'456'999'999;
  for (int i = 0; i < 3; ++i) {
    s.force[i] = 0.5 * (i + 1);
    s.torque[i] = -0.01 * (i + 1);
  }
  s.contact_count = 17;
  s.flags = kudaku_TOOL_FLAG_CLAMPED | kudaku_TOOL_FLAG_RATE_LIMITED;
}

void fill(kudaku_BodyTopology& s) {
  s.body_id = 11;
  s.generation = 4;
  s.name = dds_string_dup("sphere_r40mm");
  s.is_tool = false;
  s.mass_count = 381;
  s.spacing = 0.01;
  resize(s.springs, 1872);
  resize(s.rest_lengths, 1872);
  for (uint32_t i = 0; i < 1872; ++i) {
    s.springs._buffer[i] = {i % 381, (i * 7 + 1) % 381};
    s.rest_lengths._buffer[i] = 0.01 + 1e-6 * i;
  }
}

void fill(kudaku_BodyState& s) {
  s.body_id = 11;
  s.tick = 500;
  s.generation = 4;
  resize(s.positions, 381);
  for (uint32_t i = 0; i < 381; ++i) {
    const auto f = static_cast<float>(i);
    s.positions._buffer[i] = {0.001f * f, -0.002f * f, 0.5f + 0.0001f * f};
  }
  resize(s.spring_state, 1872);
  for (uint32_t i = 0; i < 1872; ++i)
    s.spring_state._buffer[i] = static_cast<uint8_t>(i % 3);  // elastic, yielded, broken
  s.fragment_count = 5;
  s.outcome = kudaku_OUTCOME_DISUNION;
}

void fill(kudaku_SimStatus& s) {
  s.tick = 123'456;
  s.sim_time_ns = 123'456 * 1'000'000LL;
  s.generation = 2;
  s.run_state = kudaku_RUN_STATE_PAUSED;
  s.state_hash = 0xfedc'ba98'7654'3210ULL;
  s.server_time_ns = 987'654'321;
  s.step_compute_ns = 412'000;
  s.wake_lateness_ns = -3'000;
  s.overruns = 2;
  s.rejected_commands = 5;
  s.watchdog_events = 1;
}

void fill(kudaku_SimProfile& s) {
  s.end_tick = 10'000;
  s.window_ticks = 100;
  kudaku_DurationStats* phases[] = {&s.step,       &s.forces,    &s.solve,
                                    &s.integrate,  &s.contact,   &s.plasticity,
                                    &s.fragments,  &s.dds_in,    &s.dds_out};
  int64_t base = 1000;
  for (kudaku_DurationStats* p : phases) {
    *p = {base, base * 3, base * 7};
    base += 111;
  }
  s.cg_iterations = {12, 30, 41};
  s.contact_pairs = {100, 250, 301};
}

void fill(kudaku_SimControlRequest& s) {
  set_text(s.client_id, sizeof s.client_id, "viewer-host-1234");
  s.request_id = 77;
  s.command = kudaku_CONTROL_SET_PARAMETER;
  set_text(s.argument, sizeof s.argument, "tools.0.stiffness_n_per_m");
  // A bound-filling string: 255 characters plus the terminator.
  set_text(s.value, sizeof s.value, std::string(255, 'v'));
}

void fill(kudaku_SimControlReply& s) {
  set_text(s.client_id, sizeof s.client_id, std::string(63, 'c'));
  s.request_id = 77;
  s.ok = false;
  s.effective_tick = 0;
  s.generation = 9;
  set_text(s.message, sizeof s.message, "no such parameter: tools.0.stiffness_n_per_m");
}

// ---- expect_same: field by field, so a failure names the field ---------------------------------

template <typename A>
void expect_array_eq(const A& a, const A& b) {
  for (std::size_t i = 0; i < std::size(a); ++i) EXPECT_EQ(a[i], b[i]) << "index " << i;
}

void expect_same(const kudaku_ToolCommand& a, const kudaku_ToolCommand& b) {
  EXPECT_EQ(a.tool_id, b.tool_id);
  EXPECT_EQ(a.seq, b.seq);
  EXPECT_EQ(a.client_time_ns, b.client_time_ns);
  expect_array_eq(a.position, b.position);
  expect_array_eq(a.orientation, b.orientation);
  EXPECT_EQ(a.engaged, b.engaged);
}

void expect_same(const kudaku_ToolFeedback& a, const kudaku_ToolFeedback& b) {
  EXPECT_EQ(a.tool_id, b.tool_id);
  EXPECT_EQ(a.tick, b.tick);
  EXPECT_EQ(a.applied_seq, b.applied_seq);
  EXPECT_EQ(a.applied_client_time_ns, b.applied_client_time_ns);
  EXPECT_EQ(a.server_time_ns, b.server_time_ns);
  expect_array_eq(a.force, b.force);
  expect_array_eq(a.torque, b.torque);
  EXPECT_EQ(a.contact_count, b.contact_count);
  EXPECT_EQ(a.flags, b.flags);
}

void expect_same(const kudaku_BodyTopology& a, const kudaku_BodyTopology& b) {
  EXPECT_EQ(a.body_id, b.body_id);
  EXPECT_EQ(a.generation, b.generation);
  ASSERT_NE(b.name, nullptr);
  EXPECT_STREQ(a.name, b.name);
  EXPECT_EQ(a.is_tool, b.is_tool);
  EXPECT_EQ(a.mass_count, b.mass_count);
  EXPECT_EQ(a.spacing, b.spacing);
  ASSERT_EQ(a.springs._length, b.springs._length);
  ASSERT_EQ(a.rest_lengths._length, b.rest_lengths._length);
  for (uint32_t i = 0; i < a.springs._length; ++i) {
    EXPECT_EQ(a.springs._buffer[i].a, b.springs._buffer[i].a) << "spring " << i;
    EXPECT_EQ(a.springs._buffer[i].b, b.springs._buffer[i].b) << "spring " << i;
    EXPECT_EQ(a.rest_lengths._buffer[i], b.rest_lengths._buffer[i]) << "spring " << i;
  }
}

void expect_same(const kudaku_BodyState& a, const kudaku_BodyState& b) {
  EXPECT_EQ(a.body_id, b.body_id);
  EXPECT_EQ(a.tick, b.tick);
  EXPECT_EQ(a.generation, b.generation);
  ASSERT_EQ(a.positions._length, b.positions._length);
  for (uint32_t i = 0; i < a.positions._length; ++i) {
    EXPECT_EQ(a.positions._buffer[i].x, b.positions._buffer[i].x) << "mass " << i;
    EXPECT_EQ(a.positions._buffer[i].y, b.positions._buffer[i].y) << "mass " << i;
    EXPECT_EQ(a.positions._buffer[i].z, b.positions._buffer[i].z) << "mass " << i;
  }
  ASSERT_EQ(a.spring_state._length, b.spring_state._length);
  EXPECT_EQ(0, std::memcmp(a.spring_state._buffer, b.spring_state._buffer, a.spring_state._length));
  EXPECT_EQ(a.fragment_count, b.fragment_count);
  EXPECT_EQ(a.outcome, b.outcome);
}

void expect_same(const kudaku_SimStatus& a, const kudaku_SimStatus& b) {
  EXPECT_EQ(a.tick, b.tick);
  EXPECT_EQ(a.sim_time_ns, b.sim_time_ns);
  EXPECT_EQ(a.generation, b.generation);
  EXPECT_EQ(a.run_state, b.run_state);
  EXPECT_EQ(a.state_hash, b.state_hash);
  EXPECT_EQ(a.server_time_ns, b.server_time_ns);
  EXPECT_EQ(a.step_compute_ns, b.step_compute_ns);
  EXPECT_EQ(a.wake_lateness_ns, b.wake_lateness_ns);
  EXPECT_EQ(a.overruns, b.overruns);
  EXPECT_EQ(a.rejected_commands, b.rejected_commands);
  EXPECT_EQ(a.watchdog_events, b.watchdog_events);
}

void expect_same(const kudaku_DurationStats& a, const kudaku_DurationStats& b) {
  EXPECT_EQ(a.p50_ns, b.p50_ns);
  EXPECT_EQ(a.p99_ns, b.p99_ns);
  EXPECT_EQ(a.max_ns, b.max_ns);
}

void expect_same(const kudaku_CountStats& a, const kudaku_CountStats& b) {
  EXPECT_EQ(a.p50, b.p50);
  EXPECT_EQ(a.p99, b.p99);
  EXPECT_EQ(a.max, b.max);
}

void expect_same(const kudaku_SimProfile& a, const kudaku_SimProfile& b) {
  EXPECT_EQ(a.end_tick, b.end_tick);
  EXPECT_EQ(a.window_ticks, b.window_ticks);
  expect_same(a.step, b.step);
  expect_same(a.forces, b.forces);
  expect_same(a.solve, b.solve);
  expect_same(a.integrate, b.integrate);
  expect_same(a.contact, b.contact);
  expect_same(a.plasticity, b.plasticity);
  expect_same(a.fragments, b.fragments);
  expect_same(a.dds_in, b.dds_in);
  expect_same(a.dds_out, b.dds_out);
  expect_same(a.cg_iterations, b.cg_iterations);
  expect_same(a.contact_pairs, b.contact_pairs);
}

void expect_same(const kudaku_SimControlRequest& a, const kudaku_SimControlRequest& b) {
  EXPECT_STREQ(a.client_id, b.client_id);
  EXPECT_EQ(a.request_id, b.request_id);
  EXPECT_EQ(a.command, b.command);
  EXPECT_STREQ(a.argument, b.argument);
  EXPECT_STREQ(a.value, b.value);
}

void expect_same(const kudaku_SimControlReply& a, const kudaku_SimControlReply& b) {
  EXPECT_STREQ(a.client_id, b.client_id);
  EXPECT_EQ(a.request_id, b.request_id);
  EXPECT_EQ(a.ok, b.ok);
  EXPECT_EQ(a.effective_tick, b.effective_tick);
  EXPECT_EQ(a.generation, b.generation);
  EXPECT_STREQ(a.message, b.message);
}

// ---- the typed test ------------------------------------------------------------------------------

template <typename T> constexpr TestDomain kDomainOf = TestDomain::kEnd;
template <> constexpr TestDomain kDomainOf<kudaku_ToolCommand> = TestDomain::kRoundTripToolCommand;
template <> constexpr TestDomain kDomainOf<kudaku_ToolFeedback> = TestDomain::kRoundTripToolFeedback;
template <> constexpr TestDomain kDomainOf<kudaku_BodyTopology> = TestDomain::kRoundTripBodyTopology;
template <> constexpr TestDomain kDomainOf<kudaku_BodyState> = TestDomain::kRoundTripBodyState;
template <> constexpr TestDomain kDomainOf<kudaku_SimStatus> = TestDomain::kRoundTripSimStatus;
template <> constexpr TestDomain kDomainOf<kudaku_SimProfile> = TestDomain::kRoundTripSimProfile;
template <> constexpr TestDomain kDomainOf<kudaku_SimControlRequest> =
    TestDomain::kRoundTripSimControlRequest;
template <> constexpr TestDomain kDomainOf<kudaku_SimControlReply> =
    TestDomain::kRoundTripSimControlReply;

template <typename T>
class DdsRoundTrip : public ::testing::Test {};

using AllTopicTypes =
    ::testing::Types<kudaku_ToolCommand, kudaku_ToolFeedback, kudaku_BodyTopology,
                     kudaku_BodyState, kudaku_SimStatus, kudaku_SimProfile,
                     kudaku_SimControlRequest, kudaku_SimControlReply>;

struct TopicNames {
  template <typename T>
  static std::string GetName(int) {
    // "kudaku/ToolCommand" -> "ToolCommand": test names must not contain '/'.
    const std::string name = TopicTraits<T>::name;
    return name.substr(name.find('/') + 1);
  }
};
TYPED_TEST_SUITE(DdsRoundTrip, AllTopicTypes, TopicNames);

TYPED_TEST(DdsRoundTrip, ValuesSurviveWriteAndTake) {
  using T = TypeParam;
  static_assert(kDomainOf<T> != TestDomain::kEnd, "every topic type needs a test domain");
  LoopbackDomain net(kDomainOf<T>);
  // Two participants, as the server and a client would have (in one process here).
  Participant server(net.domain);
  const Topic<T> server_topic(server);
  const Topic<T> client_topic(net.participant);
  Writer<T> writer(server_topic);
  Reader<T> reader(client_topic);
  ASSERT_TRUE(writer.wait_for_readers(1, kWaitTimeout));

  Sample<T> sent;
  fill(*sent);
  ASSERT_EQ(writer.write(*sent), DDS_RETCODE_OK);

  Sample<T> received;
  const bool got = take_until(
      reader, [&] { return reader.take_latest(*received) == 1; }, kWaitTimeout);
  ASSERT_TRUE(got) << "no " << TopicTraits<T>::name << " sample within the timeout";
  expect_same(*sent, *received);
}

// Empty sequences and an empty unbounded string are valid samples, and taking them into a
// sample that held a larger one leaves it consistent (length 0, buffers kept for reuse).
TEST(DdsRoundTripEdge, EmptySequencesOverwriteLargerOnes) {
  LoopbackDomain net(TestDomain::kRoundTripEmptySequences);
  const Topic<kudaku_BodyTopology> topic(net.participant);
  Writer<kudaku_BodyTopology> writer(topic);
  Reader<kudaku_BodyTopology> reader(topic);
  ASSERT_TRUE(writer.wait_for_readers(1, kWaitTimeout));

  Sample<kudaku_BodyTopology> full;
  fill(*full);
  Sample<kudaku_BodyTopology> received;
  ASSERT_EQ(writer.write(*full), DDS_RETCODE_OK);
  ASSERT_TRUE(take_until(reader, [&] { return reader.take_latest(*received) == 1; },
                         kWaitTimeout));

  Sample<kudaku_BodyTopology> empty;
  empty->body_id = full->body_id;
  empty->name = dds_string_dup("");
  ASSERT_EQ(writer.write(*empty), DDS_RETCODE_OK);
  ASSERT_TRUE(take_until(reader, [&] { return reader.take_latest(*received) == 1; },
                         kWaitTimeout));
  EXPECT_EQ(received->springs._length, 0u);
  EXPECT_EQ(received->rest_lengths._length, 0u);
  ASSERT_NE(received->name, nullptr);
  EXPECT_STREQ(received->name, "");
  EXPECT_EQ(received->mass_count, 0u);
}

}  // namespace
}  // namespace kudaku::dds::test
