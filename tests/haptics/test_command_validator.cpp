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
  CommandValidator v(config(), Pose{{0, 0, 0.1}, kIdentity});
  Pose out;
  EXPECT_EQ(v.check(1, {0, 0, 0.1005}, kIdentity, 0, out), Verdict::kAccepted);
  EXPECT_DOUBLE_EQ(out.position_m[2], 0.1005);
  EXPECT_EQ(v.last_seq(), 1u);
  EXPECT_EQ(v.count(Verdict::kAccepted), 1u);
  EXPECT_EQ(v.rejected(), 0u);
}

TEST(CommandValidator, RejectsNonFiniteAndKeepsThePreviousPose) {
  CommandValidator v(config(), Pose{{0, 0, 0.1}, kIdentity});
  Pose out;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(v.check(1, {nan, 0, 0.1}, kIdentity, 0, out), Verdict::kRejectedNonFinite);
  EXPECT_DOUBLE_EQ(out.position_m[2], 0.1);
  EXPECT_EQ(v.check(2, {0, 0, 0.1}, {inf, 0, 0, 0}, 1, out), Verdict::kRejectedNonFinite);
  EXPECT_EQ(v.count(Verdict::kRejectedNonFinite), 2u);
  EXPECT_EQ(v.rejected(), 2u);
  // A rejected command does not consume its seq: the same seq may come again, valid.
  EXPECT_EQ(v.check(2, {0, 0, 0.1}, kIdentity, 2, out), Verdict::kAccepted);
}

TEST(CommandValidator, NormalizesNearlyUnitQuaternionsAndRejectsOthers) {
  CommandValidator v(config(), Pose{{0, 0, 0.1}, kIdentity});
  Pose out;
  EXPECT_EQ(v.check(1, {0, 0, 0.1}, {1.0005, 0, 0, 0}, 0, out), Verdict::kNormalized);
  EXPECT_DOUBLE_EQ(out.orientation[0], 1.0);
  EXPECT_EQ(v.check(2, {0, 0, 0.1}, {0, 0, 0, 0}, 1, out), Verdict::kRejectedQuaternion);
  EXPECT_EQ(v.check(3, {0, 0, 0.1}, {0.5, 0.5, 0, 0}, 2, out), Verdict::kRejectedQuaternion);
  EXPECT_DOUBLE_EQ(out.orientation[0], 1.0);  // previous pose kept
}

TEST(CommandValidator, RejectsStaleSeqAndPositionsOutsideTheWorkspace) {
  CommandValidator v(config(), Pose{{0, 0, 0.1}, kIdentity});
  Pose out;
  ASSERT_EQ(v.check(5, {0, 0, 0.1}, kIdentity, 0, out), Verdict::kAccepted);
  EXPECT_EQ(v.check(5, {0, 0, 0.1}, kIdentity, 1, out), Verdict::kRejectedStale);
  EXPECT_EQ(v.check(4, {0, 0, 0.1}, kIdentity, 1, out), Verdict::kRejectedStale);
  EXPECT_EQ(v.check(6, {0.2, 0, 0.1}, kIdentity, 1, out), Verdict::kRejectedWorkspace);
  EXPECT_EQ(v.check(7, {0, 0, -0.001}, kIdentity, 1, out), Verdict::kRejectedWorkspace);
  v.reset_seq();
  EXPECT_EQ(v.check(1, {0, 0, 0.1}, kIdentity, 2, out), Verdict::kAccepted);
}

TEST(CommandValidator, LimitsAJumpToTheMaximumSpeedAlongIt) {
  CommandValidator v(config(), Pose{{0, 0, 0.1}, kIdentity});
  Pose out;
  ASSERT_EQ(v.check(1, {0, 0, 0.1}, kIdentity, 0, out), Verdict::kAccepted);
  // 5 cm in one tick at 1 m/s max: moved 1 mm toward it.
  EXPECT_EQ(v.check(2, {0.05, 0, 0.1}, kIdentity, 1, out), Verdict::kLimited);
  EXPECT_NEAR(out.position_m[0], 0.001, 1e-12);
  // Two ticks later, 2 mm more is allowed (time since the last accepted command).
  EXPECT_EQ(v.check(3, {0.003, 0, 0.1}, kIdentity, 3, out), Verdict::kAccepted);
  EXPECT_DOUBLE_EQ(out.position_m[0], 0.003);
}

TEST(CommandValidator, RejectsAJumpWhenThePolicySaysSo) {
  ValidatorConfig c = config();
  c.speed_policy = SpeedPolicy::kReject;
  CommandValidator v(c, Pose{{0, 0, 0.1}, kIdentity});
  Pose out;
  EXPECT_EQ(v.check(1, {0.05, 0, 0.1}, kIdentity, 0, out), Verdict::kRejectedSpeed);
  EXPECT_DOUBLE_EQ(out.position_m[0], 0.0);
}

}  // namespace
}  // namespace kudaku::haptics
