#include <gtest/gtest.h>

#include <cmath>

#include "haptics/tool_session.hpp"

namespace kudaku::haptics {
namespace {

constexpr std::uint64_t kDevice = 0x1111, kOther = 0x2222;

SessionConfig config() {
  SessionConfig c;
  c.tick_s = 1e-3;
  c.release_after_s = 0.020;
  c.hold_ramp_s = 0.010;
  c.engage_ramp_s = 0.100;         // 100 ticks
  c.anchor_speed_m_per_s = 0.1;    // 0.1 mm a tick
  c.anchor_angular_speed_rad_per_s = 1.0;
  c.anchor_settle_s = 0.01;
  c.settle_window_s = 0.005;       // 5 ticks
  c.settle_tolerance_n = 0.02;
  c.settle_timeout_s = 0.5;
  return c;
}

Pose at(double x, double y, double z) { return Pose{{x, y, z}, kIdentityQuat}; }

// Sends `device` from the owner every tick until the gain is 1; returns the ticks it took.
int engage_fully(ToolSession& s, const Pose& device, std::uint64_t& tick, int limit = 5000) {
  for (int k = 0; k < limit; ++k) {
    ++tick;
    if (s.offer(kDevice, true) == Claim::kForeign) return -1;
    s.command(device, true, false, tick);
    if (s.advance(tick, false).gain >= 1.0) return k + 1;
  }
  return -1;
}

TEST(ToolSession, TheFirstEngagedWriterOwnsTheToolAndNoOtherWriterMovesIt) {
  ToolSession s(config(), at(0, 0, 0.07));
  EXPECT_EQ(s.offer(kOther, false), Claim::kIgnored);  // disengaged: claims nothing
  EXPECT_FALSE(s.owned());
  EXPECT_EQ(s.offer(kDevice, true), Claim::kClaimed);
  EXPECT_EQ(s.owner(), kDevice);
  EXPECT_EQ(s.offer(kDevice, true), Claim::kOwner);
  EXPECT_EQ(s.offer(kOther, true), Claim::kForeign);
  EXPECT_EQ(s.offer(kOther, false), Claim::kForeign);
  EXPECT_EQ(s.foreign(), 2u);
  EXPECT_EQ(s.claims(), 1u);
}

TEST(ToolSession, TheOwnerKeepsTheToolWithItsSwitchReleasedAndLosesItWhenSilent) {
  ToolSession s(config(), at(0, 0, 0.07));
  std::uint64_t tick = 0;
  ASSERT_EQ(s.offer(kDevice, true), Claim::kClaimed);
  s.command(at(0, 0, 0.07), true, false, ++tick);
  s.advance(tick, false);
  // Released switch: still the owner, output off and flagged.
  for (int k = 0; k < 15; ++k) {
    ASSERT_EQ(s.offer(kDevice, false), Claim::kOwner);
    s.command(at(0, 0, 0.07), false, false, ++tick);
    const SessionOutput o = s.advance(tick, false);
    EXPECT_FALSE(o.output_on);
    EXPECT_TRUE(o.disengaged);
    EXPECT_EQ(s.offer(kOther, true), Claim::kForeign);
  }
  // Silent for release_after (20 ticks): free again, and then another writer may claim it.
  for (int k = 0; k < 20; ++k) EXPECT_TRUE(s.advance(++tick, false).flags == 0) << k;
  EXPECT_TRUE(s.owned());
  EXPECT_TRUE(s.advance(++tick, false).flags & kFlagUnowned);
  EXPECT_FALSE(s.owned());
  EXPECT_EQ(s.releases(), 1u);
  EXPECT_EQ(s.offer(kOther, true), Claim::kClaimed);
  // A writer that leaves frees the tool at once; a stranger leaving changes nothing.
  s.writer_gone(kDevice);
  EXPECT_EQ(s.owner(), kOther);
  s.writer_gone(kOther);
  EXPECT_FALSE(s.owned());
}

TEST(ToolSession, AClaimReAnchorsThenApproachesAtTheAnchorSpeedThenRampsTheGainIn) {
  const SessionConfig c = config();
  ToolSession s(c, at(0, 0, 0.07));  // the scene's tool pose
  const Pose device = at(0, 0, 0.03);  // 4 cm below it
  std::uint64_t tick = 0;
  ASSERT_EQ(s.offer(kDevice, true), Claim::kClaimed);
  s.command(device, true, false, ++tick);
  SessionOutput o = s.advance(tick, false);
  // The target has not jumped to the device: it is where the tool was, minus one step.
  EXPECT_NEAR(o.target.position_m[2], 0.07 - 0.1e-3, 1e-12);
  EXPECT_EQ(o.gain, 0.0);
  EXPECT_TRUE(o.flags & kFlagEngaging);
  double prev = o.target.position_m[2];
  int approach_ticks = 1;
  while (s.approaching()) {
    s.command(device, true, false, ++tick);
    o = s.advance(tick, false);
    EXPECT_LE(prev - o.target.position_m[2], 0.1e-3 + 1e-15);  // never faster than 0.1 m/s
    EXPECT_GE(o.target.position_m[2], 0.03);                    // never past the device
    if (s.approaching()) {
      EXPECT_EQ(o.gain, 0.0);
    }
    prev = o.target.position_m[2];
    ASSERT_LT(++approach_ticks, 2000);
  }
  EXPECT_EQ(o.target.position_m[2], 0.03);
  // 4 cm at 0.1 mm a tick is 400 ticks, plus the settling tail of a few time constants.
  EXPECT_GE(approach_ticks, 380);
  EXPECT_LE(approach_ticks, 500);
  // Then (the raw force steady for 5 ticks) the gain rises linearly to 1 over the engage ramp
  // (100 ticks).
  const int ramp = engage_fully(s, device, tick);
  EXPECT_GE(ramp, 100);
  EXPECT_LE(ramp, 112);
  o = s.advance(++tick, false);
  EXPECT_EQ(o.flags & kFlagEngaging, 0u);
}

TEST(ToolSession, TheRampWaitsUntilTheRawForceIsSteady) {
  ToolSession s(config(), at(0, 0, 0.07));
  std::uint64_t tick = 0;
  ASSERT_EQ(s.offer(kDevice, true), Claim::kClaimed);
  // Arrived at once (device at the tool), but the raw force rings at +-0.1 N for 200 ticks.
  for (int k = 0; k < 200; ++k) {
    s.command(at(0, 0, 0.07), true, false, ++tick);
    const double raw = 0.5 + 0.1 * std::sin(0.3 * k);
    const SessionOutput o = s.advance(tick, false, raw);
    EXPECT_EQ(o.gain, 0.0) << k;
    EXPECT_TRUE(o.flags & kFlagEngaging);
  }
  EXPECT_TRUE(s.settling());
  // Steady from now on: within one or two windows the ramp starts.
  int ticks = 0;
  while (s.settling() && ticks < 50) {
    s.command(at(0, 0, 0.07), true, false, ++tick);
    s.advance(tick, false, 0.5);
    ++ticks;
  }
  EXPECT_FALSE(s.settling());
  EXPECT_LE(ticks, 11);
  // And a force that never settles still ramps in after the timeout (0.5 s).
  ToolSession t(config(), at(0, 0, 0.07));
  ASSERT_EQ(t.offer(kDevice, true), Claim::kClaimed);
  int k = 0;
  for (; k < 2000 && t.gain() == 0.0; ++k) {
    t.command(at(0, 0, 0.07), true, false, ++tick);
    t.advance(tick, false, 0.5 + 0.1 * std::sin(0.3 * k));
  }
  EXPECT_GE(k, 500);
  EXPECT_LE(k, 502);
}

TEST(ToolSession, AJumpOrAReEngagementRestartsTheRamp) {
  ToolSession s(config(), at(0, 0, 0.07));
  std::uint64_t tick = 0;
  ASSERT_GT(engage_fully(s, at(0, 0, 0.07), tick), 0);
  // A jump of 3 cm: the target stays put, the gain is 0 again.
  ASSERT_EQ(s.offer(kDevice, true), Claim::kOwner);
  s.command(at(0.03, 0, 0.07), true, /*jump=*/true, ++tick);
  SessionOutput o = s.advance(tick, false);
  EXPECT_NEAR(o.target.position_m[0], 0.1e-3, 1e-12);
  EXPECT_EQ(o.gain, 0.0);
  EXPECT_EQ(s.reanchors(), 2u);  // the claim and the jump
  ASSERT_GT(engage_fully(s, at(0.03, 0, 0.07), tick), 0);
  // Switch released and pressed again: the gain ramps in again, the target does not move.
  s.command(at(0.03, 0, 0.07), false, false, ++tick);
  o = s.advance(tick, false);
  EXPECT_FALSE(o.output_on);
  EXPECT_EQ(o.gain, 0.0);
  s.command(at(0.03, 0, 0.07), true, false, ++tick);
  o = s.advance(tick, false);
  EXPECT_TRUE(o.output_on);
  EXPECT_LT(o.gain, 0.02);
  EXPECT_EQ(o.target.position_m[0], 0.03);
}

TEST(ToolSession, AHoldRampsTheGainDownAndItsEndReAnchors) {
  ToolSession s(config(), at(0, 0, 0.07));
  std::uint64_t tick = 0;
  ASSERT_GT(engage_fully(s, at(0, 0, 0.05), tick), 0);
  const Pose held_target = s.target();
  // Paused: 10 ticks from 1 to 0, no world command; the device moves 3 cm up meanwhile.
  double prev = 1.0;
  for (int k = 1; k <= 30; ++k) {
    ASSERT_EQ(s.offer(kDevice, true), Claim::kOwner);
    s.command(at(0, 0, 0.05 + 0.001 * k), true, false, ++tick);
    const SessionOutput o = s.advance(tick, true);
    EXPECT_FALSE(o.drive);
    EXPECT_TRUE(o.flags & kFlagHold);
    EXPECT_LE(o.gain, prev);
    if (k >= 10) {
      EXPECT_EQ(o.gain, 0.0) << k;
    }
    prev = o.gain;
  }
  // Resumed: the target starts where it was held, not at the device 3 cm away.
  s.command(at(0, 0, 0.08), true, false, ++tick);
  const SessionOutput o = s.advance(tick, false);
  EXPECT_TRUE(o.drive);
  EXPECT_NEAR(o.target.position_m[2], held_target.position_m[2] + 0.1e-3, 1e-12);
  EXPECT_EQ(o.gain, 0.0);
  EXPECT_TRUE(o.flags & kFlagEngaging);
}

TEST(ToolSession, OrientationApproachesAtTheAngularSpeed) {
  ToolSession s(config(), at(0, 0, 0.07));
  std::uint64_t tick = 0;
  const double half = 0.25;  // the device is turned 0.5 rad about x
  const Pose device{{0, 0, 0.07}, {std::cos(half), std::sin(half), 0, 0}};
  ASSERT_EQ(s.offer(kDevice, true), Claim::kClaimed);
  double prev = 0.0;
  int ticks = 0;
  do {
    s.command(device, true, false, ++tick);
    const SessionOutput o = s.advance(tick, false);
    const double a = angle(o.target.orientation);
    EXPECT_LE(a - prev, 1e-3 + 1e-12);  // 1 rad/s
    prev = a;
    ASSERT_LT(++ticks, 3000);
  } while (s.approaching());
  EXPECT_NEAR(prev, 0.5, 1e-9);
  EXPECT_GE(ticks, 480);
}

TEST(ToolSession, ANewWorldKeepsTheOwnerAndReAnchorsAtTheNewScenePose) {
  ToolSession old_world(config(), at(0, 0, 0.07));
  std::uint64_t tick = 0;
  ASSERT_GT(engage_fully(old_world, at(0, 0, 0.05), tick), 0);
  ToolSession s(config(), at(0.2, 0, 0.07));
  s.inherit(old_world);
  s.new_world(at(0.2, 0, 0.07));
  EXPECT_EQ(s.owner(), kDevice);
  EXPECT_EQ(s.offer(kDevice, true), Claim::kOwner);
  s.command(at(0, 0, 0.05), true, false, ++tick);
  const SessionOutput o = s.advance(tick, false);
  EXPECT_NEAR(o.target.position_m[0], 0.2 - 0.1e-3 * 0.2 / std::hypot(0.2, 0.02), 1e-9);
  EXPECT_EQ(o.gain, 0.0);
}

}  // namespace
}  // namespace kudaku::haptics
