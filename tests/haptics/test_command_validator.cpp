#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "haptics/command_validator.hpp"

namespace kudaku::haptics {
namespace {

constexpr Quat4 kIdentity{1, 0, 0, 0};

ValidatorConfig config() {
  ValidatorConfig c;
  c.workspace_min_m = {-0.1, -0.1, 0.0};
  c.workspace_max_m = {0.1, 0.1, 0.2};
  c.max_speed_m_per_s = 1.0;  // 1 mm per 1 ms tick
  return c;
}

TEST(CommandValidator, AcceptsAValidCommandAndRemembersIt) {
  CommandValidator v(config());
  Pose out;
  EXPECT_EQ(v.check(1, {0, 0, 0.1005}, kIdentity, 0, out), Verdict::kAccepted);
  EXPECT_DOUBLE_EQ(out.position_m[2], 0.1005);
  EXPECT_EQ(v.last_seq(), 1u);
  EXPECT_EQ(v.count(Verdict::kAccepted), 1u);
  EXPECT_EQ(v.rejected(), 0u);
}

TEST(CommandValidator, RejectsNonFiniteAndKeepsThePreviousPose) {
  CommandValidator v(config());
  Pose out;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  out.position_m = {0, 0, 0.1};
  EXPECT_EQ(v.check(1, {nan, 0, 0.1}, kIdentity, 0, out), Verdict::kRejectedNonFinite);
  EXPECT_DOUBLE_EQ(out.position_m[2], 0.1);  // untouched
  EXPECT_EQ(v.check(2, {0, 0, 0.1}, {inf, 0, 0, 0}, 1, out), Verdict::kRejectedNonFinite);
  EXPECT_EQ(v.count(Verdict::kRejectedNonFinite), 2u);
  EXPECT_EQ(v.rejected(), 2u);
  // A rejected command does not consume its seq: the same seq may come again, valid.
  EXPECT_EQ(v.check(2, {0, 0, 0.1}, kIdentity, 2, out), Verdict::kAccepted);
}

TEST(CommandValidator, NormalizesNearlyUnitQuaternionsAndRejectsOthers) {
  CommandValidator v(config());
  Pose out;
  EXPECT_EQ(v.check(1, {0, 0, 0.1}, {1.0005, 0, 0, 0}, 0, out), Verdict::kNormalized);
  EXPECT_DOUBLE_EQ(out.orientation[0], 1.0);
  EXPECT_EQ(v.check(2, {0, 0, 0.1}, {0, 0, 0, 0}, 1, out), Verdict::kRejectedQuaternion);
  EXPECT_EQ(v.check(3, {0, 0, 0.1}, {0.5, 0.5, 0, 0}, 2, out), Verdict::kRejectedQuaternion);
  EXPECT_DOUBLE_EQ(out.orientation[0], 1.0);  // previous pose kept
}

TEST(CommandValidator, RejectsStaleSeqAndPositionsOutsideTheWorkspace) {
  CommandValidator v(config());
  Pose out;
  ASSERT_EQ(v.check(5, {0, 0, 0.1}, kIdentity, 0, out), Verdict::kAccepted);
  EXPECT_EQ(v.check(5, {0, 0, 0.1}, kIdentity, 1, out), Verdict::kRejectedStale);
  EXPECT_EQ(v.check(4, {0, 0, 0.1}, kIdentity, 1, out), Verdict::kRejectedStale);
  EXPECT_EQ(v.check(6, {0.2, 0, 0.1}, kIdentity, 1, out), Verdict::kRejectedWorkspace);
  EXPECT_EQ(v.check(7, {0, 0, -0.001}, kIdentity, 1, out), Verdict::kRejectedWorkspace);
  // Any seq, even the largest, only orders one session: a new session starts from scratch.
  EXPECT_EQ(v.check(UINT64_MAX, {0, 0, 0.1}, kIdentity, 2, out), Verdict::kAccepted);
  EXPECT_EQ(v.check(8, {0, 0, 0.1}, kIdentity, 3, out), Verdict::kRejectedStale);
  v.begin_session();
  EXPECT_EQ(v.check(1, {0, 0, 0.1}, kIdentity, 4, out), Verdict::kAccepted);
}

TEST(CommandValidator, ReportsAJumpInPositionOrOrientationAndPassesThePoseOn) {
  ValidatorConfig c = config();
  c.max_angular_speed_rad_per_s = 10.0;  // 0.01 rad per tick
  CommandValidator v(c);
  Pose out;
  // The first command of a session is not speed-checked: the tool is re-anchored to it.
  ASSERT_EQ(v.check(1, {0.09, 0, 0.1}, kIdentity, 0, out), Verdict::kAccepted);
  ASSERT_EQ(v.check(2, {0, 0, 0.1}, kIdentity, 1, out), Verdict::kJump);
  EXPECT_DOUBLE_EQ(out.position_m[0], 0.0);  // the device pose, as it is
  // 5 cm in one tick at 1 m/s max: a jump; the new pose is the reference from now on.
  EXPECT_EQ(v.check(3, {0.05, 0, 0.1}, kIdentity, 2, out), Verdict::kJump);
  EXPECT_DOUBLE_EQ(out.position_m[0], 0.05);
  // Two ticks later, 2 mm more is allowed (time since the last accepted command).
  EXPECT_EQ(v.check(4, {0.052, 0, 0.1}, kIdentity, 4, out), Verdict::kAccepted);
  // Orientation: 0.005 rad in a tick is fine, 0.2 rad is a jump.
  const double h1 = 0.0025, h2 = 0.1025;  // half angles about z
  EXPECT_EQ(v.check(5, {0.052, 0, 0.1}, {std::cos(h1), 0, 0, std::sin(h1)}, 5, out),
            Verdict::kAccepted);
  EXPECT_EQ(v.check(6, {0.052, 0, 0.1}, {std::cos(h2), 0, 0, std::sin(h2)}, 6, out),
            Verdict::kJump);
  EXPECT_EQ(v.count(Verdict::kJump), 3u);
  EXPECT_EQ(v.rejected(), 0u);
}

TEST(CommandValidator, RejectsAJumpWhenThePolicySaysSo) {
  ValidatorConfig c = config();
  c.speed_policy = SpeedPolicy::kReject;
  CommandValidator v(c);
  Pose out;
  ASSERT_EQ(v.check(1, {0.0, 0, 0.1}, kIdentity, 0, out), Verdict::kAccepted);
  EXPECT_EQ(v.check(2, {0.05, 0, 0.1}, kIdentity, 1, out), Verdict::kRejectedSpeed);
  EXPECT_DOUBLE_EQ(out.position_m[0], 0.0);
  // The reference stays the last accepted pose: a small step from there is fine.
  EXPECT_EQ(v.check(3, {0.0005, 0, 0.1}, kIdentity, 2, out), Verdict::kAccepted);
}

}  // namespace
}  // namespace kudaku::haptics
