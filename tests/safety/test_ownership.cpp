// Tool ownership (docs/safety.md, "Ownership"): one writer drives a tool at a time, and no other
// participant on the domain, with any ids or seqs, moves it or pushes the person holding it.
// The attacks of the issue that brought ownership in, each against the server tick by tick, from
// plain DDS participants of their own.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>

#include "server_rig.hpp"
#include "test_domains.hpp"

namespace kudaku::test {
namespace {

constexpr std::uint32_t kTool = 1;  // poke.yaml: the tool is body 1
constexpr double kTouchZ = 0.059;   // tool origin height where its tip meets the block [m]

Vec3d start_of(const ServerRig& r) {
  const core::Vec3 p = r.loop->world().state().tool_target_position_m[0];
  return {p.x(), p.y(), p.z()};
}

// Ticks with `d` sending `p` until the feedback names it as the owner (the publisher resolves
// the GUID within a few ms) and the force has ramped in (no ENGAGING flag).
void engage(ServerRig& r, TestDevice& d, const Vec3d& p) {
  for (int k = 0; k < 3000; ++k) {
    d.send(p);
    const kudaku_ToolFeedback fb = r.tick(d);
    if (owned_by(fb, d.guid) && !(fb.flags & kudaku_TOOL_FLAG_ENGAGING)) return;
  }
  FAIL() << "the device never owned the tool with the force ramped in";
}

// Lowers the device from its pose to z at 0.05 m/s and holds; returns the last feedback.
kudaku_ToolFeedback press(ServerRig& r, TestDevice& d, Vec3d& p, double z, int hold) {
  kudaku_ToolFeedback fb{};
  while (p[2] > z) {
    p[2] = std::max(z, p[2] - 0.05e-3);
    d.send(p);
    fb = r.tick(d);
  }
  for (int k = 0; k < hold; ++k) {
    d.send(p);
    fb = r.tick(d);
  }
  return fb;
}

TEST(Ownership, ASecondWriterNeverDrivesAToolWhoseOwnerHasReleasedItsSwitch) {
  ServerRig r(id(Domain::kSecondWriter));
  TestDevice device(r.domain, kTool), intruder(r.domain, kTool);
  Vec3d p = start_of(r);
  ASSERT_NO_FATAL_FAILURE(engage(r, device, p));
  const kudaku_ToolFeedback pressed = press(r, device, p, kTouchZ - 0.004, 200);
  ASSERT_GT(device.rendered(pressed), 0.0);
  // The person releases the dead-man switch and holds still; the intruder pushes the tool 1 cm
  // further down with ever higher seqs, engaged.
  const core::Vec3 held = r.loop->world().state().tool_target_position_m[0];
  bool foreign_flag = false;
  for (int k = 0; k < 500; ++k) {
    device.send(p, /*engaged=*/false);
    intruder.send({p[0], p[1], p[2] - 0.01}, true, kIdentity, 1'000'000 + static_cast<std::uint64_t>(k));
    const kudaku_ToolFeedback fb = r.tick(device);
    ASSERT_TRUE(owned_by(fb, device.guid)) << k;  // the owner stays the owner
    EXPECT_EQ(norm3(fb.force), 0.0) << k;
    EXPECT_TRUE(fb.flags & kudaku_TOOL_FLAG_DISENGAGED) << k;
    EXPECT_EQ(fb.applied_seq, device.next_seq) << k;  // the device's command, not the intruder's
    foreign_flag = foreign_flag || (fb.flags & kudaku_TOOL_FLAG_FOREIGN_INPUT);
    const core::Vec3 target = r.loop->world().state().tool_target_position_m[0];
    EXPECT_NEAR(target.z(), held.z(), 1e-12) << k;  // never moved toward the intruder's pose
  }
  EXPECT_TRUE(foreign_flag);
  const server::ToolChannel* t = r.loop->tool(kTool);
  ASSERT_NE(t, nullptr);
  // Refused at reception (the filter) or in the tick: every one of the 500 is counted.
  EXPECT_EQ(t->session.owner() != 0, true);
  EXPECT_GE(r.loop->rejected_commands(), 500u);
  // The intruder's own view: the feedback is not addressed to it, so it renders nothing either.
  kudaku_ToolFeedback seen = intruder.feedback_of(r.tick());
  EXPECT_EQ(intruder.rendered(seen), 0.0);
}

TEST(Ownership, AFloodOfUnknownToolIdsNeverTripsTheWatchdogOfTheRealTool) {
  ServerRig r(id(Domain::kUnknownFlood));
  TestDevice device(r.domain, kTool);
  Vec3d p = start_of(r);
  ASSERT_NO_FATAL_FAILURE(engage(r, device, p));
  // Another participant: 5000 distinct unknown ids in one burst, then disposes of 5000 more
  // (a dispose carries no data: it reaches the reader's instance table, bounded by its limits).
  kd::Participant flood_participant(r.domain);
  kd::Topic<kudaku_ToolCommand> topic(flood_participant);
  kd::Writer<kudaku_ToolCommand> flood(topic);
  const std::uint64_t before = r.loop->rejected_commands();
  kudaku_ToolCommand c{};
  c.orientation[0] = 1;
  c.engaged = true;
  c.seq = 1;
  for (std::uint32_t i = 0; i < 5000; ++i) {
    c.tool_id = 1000 + i;
    ASSERT_EQ(flood.write(c), DDS_RETCODE_OK);
  }
  for (std::uint32_t i = 0; i < 5000; ++i) {
    c.tool_id = 100000 + i;
    (void)flood.dispose(c);
  }
  for (int k = 0; k < 100; ++k) {
    device.send(p);
    const kudaku_ToolFeedback fb = r.tick(device);
    EXPECT_FALSE(fb.flags & kudaku_TOOL_FLAG_WATCHDOG) << k;
    EXPECT_EQ(fb.applied_seq, device.next_seq) << k;  // served at every tick
    EXPECT_TRUE(owned_by(fb, device.guid)) << k;
  }
  EXPECT_EQ(r.loop->watchdog_events(), 0u);
  EXPECT_GE(r.loop->rejected_commands() - before, 5000u);  // the unknown ids, counted
}

TEST(Ownership, NoSeqValueLocksAToolOut) {
  ServerRig r(id(Domain::kExtremeSeq));
  TestDevice device(r.domain, kTool), intruder(r.domain, kTool);
  const Vec3d p = start_of(r);
  constexpr std::uint64_t kMax = std::numeric_limits<std::uint64_t>::max();
  // While the tool is free, the intruder's disengaged max-seq commands claim nothing.
  for (int k = 0; k < 10; ++k) {
    intruder.send(p, false, kIdentity, kMax);
    r.tick();
  }
  EXPECT_EQ(r.loop->tool(kTool)->session.owner(), 0u);
  ASSERT_NO_FATAL_FAILURE(engage(r, device, p));
  // The intruder's max seq while the device owns the tool: the device goes on from its seq.
  for (int k = 0; k < 50; ++k) {
    intruder.send(p, true, kIdentity, kMax);
    device.send(p);
    const kudaku_ToolFeedback fb = r.tick(device);
    EXPECT_EQ(fb.applied_seq, device.next_seq) << k;
  }
  // The owner itself sends the max seq once: its following commands are stale, so the tool goes
  // quiet, is released after the watchdog time, and the device's next command claims it again,
  // from any seq.
  device.send(p, true, kIdentity, kMax);
  r.tick(device);
  std::uint64_t tick_back = 0;
  for (int k = 1; k <= 200 && tick_back == 0; ++k) {
    device.send(p);
    const kudaku_ToolFeedback fb = r.tick(device);
    if (fb.applied_seq == device.next_seq) tick_back = static_cast<std::uint64_t>(k);
  }
  ASSERT_NE(tick_back, 0u) << "the device never got its tool back";
  // Within the watchdog time and the ramp (20 ticks), and a tick to claim.
  EXPECT_LE(tick_back, 25u);
  EXPECT_GE(r.loop->tool(kTool)->session.claims(), 2u);
  std::printf("the device drove its tool again %llu ticks after sending seq 2^64-1\n",
              static_cast<unsigned long long>(tick_back));
}

TEST(Ownership, WhenTheOwnersWriterLeavesTheToolIsFreeAtOnce) {
  ServerRig r(id(Domain::kWriterLeaves));
  const Vec3d p = start_of(r);
  auto first = std::make_unique<TestDevice>(r.domain, kTool);
  ASSERT_NO_FATAL_FAILURE(engage(r, *first, p));
  TestDevice second(r.domain, kTool);
  second.send(p);
  kudaku_ToolFeedback fb = r.tick(second);
  EXPECT_FALSE(owned_by(fb, second.guid));
  // Its participant and writer are deleted. The instance lives on (the second writer has it
  // registered), so no unregister notice comes: the server's publisher sees the owner's writer
  // unmatched and frees the tool. Ticks 20 ms apart leave it time to look; the watchdog alone
  // would take 20 ticks.
  first.reset();
  int ticks = 0;
  for (; ticks < 200; ++ticks) {
    second.send(p);
    fb = r.tick(second);
    if (fb.applied_seq == second.next_seq) break;
    dds_sleepfor(DDS_MSECS(20));
  }
  EXPECT_LT(ticks, 15);
  EXPECT_EQ(r.loop->tool(kTool)->session.releases(), 1u);
}

TEST(Ownership, OfTwoDevicesEngagingAtOnceExactlyOneOwnsTheToolAndTheOtherRendersNothing) {
  ServerRig r(id(Domain::kTwoDevicesRace));
  TestDevice a(r.domain, kTool), b(r.domain, kTool);
  Vec3d p = start_of(r);
  kudaku_ToolFeedback fa{}, fb{};
  for (int k = 0; k < 400; ++k) {
    a.send(p);
    b.send({p[0], p[1], p[2] - 0.004});  // b would press the tool into the block
    const std::uint64_t t = r.tick();
    fa = a.feedback_of(t);
    fb = b.feedback_of(t);
  }
  const bool a_owns = owned_by(fa, a.guid), b_owns = owned_by(fb, b.guid);
  EXPECT_NE(a_owns, b_owns) << "exactly one owner";
  TestDevice& loser = a_owns ? b : a;
  const kudaku_ToolFeedback& lost = a_owns ? fb : fa;
  EXPECT_EQ(loser.rendered(lost), 0.0);
  EXPECT_TRUE(lost.flags & kudaku_TOOL_FLAG_FOREIGN_INPUT);
}

}  // namespace
}  // namespace kudaku::test
