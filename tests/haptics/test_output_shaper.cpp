#include <gtest/gtest.h>

#include <limits>

#include "haptics/output_shaper.hpp"

namespace kudaku::haptics {
namespace {

ShapeInput on(std::uint64_t ticks_since_command, double gain = 1.0) {
  return ShapeInput{true, false, ticks_since_command, gain};
}
ShapeInput disengaged() { return ShapeInput{false, true, 0, 0.0}; }

DeviceProfile profile() {
  DeviceProfile p = *builtin_profile("touch");  // 3.3 N, 1000 N/s
  p.max_torque_nm = 0.1;
  p.max_torque_rate_nm_per_s = 100;
  return p;
}

TEST(OutputShaper, DisengagedIsZeroAtOnce) {
  OutputShaper s(profile(), ShaperConfig{});
  for (int i = 0; i < 10; ++i) s.shape({1, 0, 0}, {0, 0, 0}, on(0));
  const ShapedOutput o = s.shape({1, 0, 0}, {0.01, 0, 0}, disengaged());
  EXPECT_EQ(o.force_n, (Vec3{0, 0, 0}));
  EXPECT_EQ(o.torque_nm, (Vec3{0, 0, 0}));
  EXPECT_TRUE(o.flags & kFlagDisengaged);
}

TEST(OutputShaper, NeverAboveTheClampAndAlongTheSameDirection) {
  OutputShaper s(profile(), ShaperConfig{});
  ShapedOutput o;
  for (int i = 0; i < 100; ++i) {
    o = s.shape({30, 40, 0}, {1, 0, 0}, on(0));
    EXPECT_LE(norm(o.force_n), 3.3 + 1e-12);
    EXPECT_LE(norm(o.torque_nm), 0.1 + 1e-12);
    EXPECT_TRUE(o.flags & kFlagClamped);
  }
  EXPECT_NEAR(o.force_n[0], 3.3 * 0.6, 1e-9);
  EXPECT_NEAR(o.force_n[1], 3.3 * 0.8, 1e-9);
}

TEST(OutputShaper, LimitsTheForceRate) {
  OutputShaper s(profile(), ShaperConfig{});
  // 1000 N/s at 1 ms: at most 1 N per tick.
  ShapedOutput o = s.shape({0, 0, 3}, {0, 0, 0}, on(0));
  EXPECT_NEAR(o.force_n[2], 1.0, 1e-12);
  EXPECT_TRUE(o.flags & kFlagRateLimited);
  o = s.shape({0, 0, 3}, {0, 0, 0}, on(0));
  EXPECT_NEAR(o.force_n[2], 2.0, 1e-12);
  o = s.shape({0, 0, 3}, {0, 0, 0}, on(0));
  EXPECT_NEAR(o.force_n[2], 3.0, 1e-12);
  o = s.shape({0, 0, 3}, {0, 0, 0}, on(0));
  EXPECT_FALSE(o.flags & kFlagRateLimited);
}

TEST(OutputShaper, WatchdogRampsToZeroAndCountsOneTrip) {
  ShaperConfig c;  // 10 ms timeout, 10 ms ramp
  OutputShaper s(profile(), c);
  for (int i = 0; i < 5; ++i) s.shape({0, 0, 2}, {0, 0, 0}, on(0));
  double prev = 2.0;
  for (std::uint64_t age = 1; age <= 30; ++age) {
    const ShapedOutput o = s.shape({0, 0, 2}, {0, 0, 0}, on(age));
    if (age <= 10) {
      EXPECT_DOUBLE_EQ(o.force_n[2], 2.0) << age;
      EXPECT_FALSE(o.flags & kFlagWatchdog);
    } else {
      EXPECT_TRUE(o.flags & kFlagWatchdog);
      EXPECT_LE(o.force_n[2], prev);
      if (age >= 20) {
        EXPECT_DOUBLE_EQ(o.force_n[2], 0.0) << age;
      }
    }
    prev = o.force_n[2];
  }
  EXPECT_EQ(s.watchdog_trips(), 1u);
  // A fresh command ends it; the next silence is a second trip.
  EXPECT_FALSE(s.shape({0, 0, 2}, {0, 0, 0}, on(0)).flags & kFlagWatchdog);
  s.shape({0, 0, 2}, {0, 0, 0}, on(11));
  EXPECT_EQ(s.watchdog_trips(), 2u);
}

TEST(OutputShaper, ADeviceWithoutTorqueDropsItWithoutFlaggingAClamp) {
  const DeviceProfile touch = *builtin_profile("touch");
  ASSERT_EQ(touch.max_torque_nm, 0.0);
  OutputShaper s(touch, ShaperConfig{});
  ShapedOutput o;
  for (int i = 0; i < 10; ++i) o = s.shape({0.5, 0, 0}, {1e-3, 2e-3, 0}, on(0));
  EXPECT_EQ(o.torque_nm, (Vec3{0, 0, 0}));
  EXPECT_FALSE(o.flags & kFlagClamped);
  EXPECT_NEAR(o.force_n[0], 0.5, 1e-12);
  // A force beyond the device's limit is still a clamp.
  for (int i = 0; i < 10000; ++i) o = s.shape({30, 0, 0}, {0, 0, 0}, on(0));
  EXPECT_TRUE(o.flags & kFlagClamped);
}

TEST(OutputShaper, NonFiniteWrenchGivesZero) {
  OutputShaper s(profile(), ShaperConfig{});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const ShapedOutput o = s.shape({nan, 0, 0}, {0, 0, 0}, on(0));
  EXPECT_EQ(o.force_n, (Vec3{0, 0, 0}));
}

TEST(OutputShaper, TheGainScalesTheOutputAndOffIsZeroWithoutTheDisengagedFlag) {
  OutputShaper s(profile(), ShaperConfig{});
  ShapedOutput o;
  for (int i = 0; i < 10; ++i) o = s.shape({0, 0, 0.8}, {0, 0, 0}, on(0, 0.25));
  EXPECT_NEAR(o.force_n[2], 0.2, 1e-12);
  EXPECT_FALSE(o.flags & kFlagRateLimited);
  // A gain outside [0, 1] or not finite is taken as its nearest bound (0 when NaN).
  o = s.shape({0, 0, 0.8}, {0, 0, 0}, on(0, 7.0));
  EXPECT_NEAR(o.force_n[2], 0.8, 1e-12);
  o = s.shape({0, 0, 0.8}, {0, 0, 0}, on(0, std::numeric_limits<double>::quiet_NaN()));
  EXPECT_NEAR(o.force_n[2], 0.0, 1e-12);
  o = s.shape({0, 0, 0.8}, {0, 0, 0}, ShapeInput{});  // no owner: zero, no DISENGAGED
  EXPECT_EQ(o.force_n, (Vec3{0, 0, 0}));
  EXPECT_FALSE(o.flags & kFlagDisengaged);
}

}  // namespace
}  // namespace kudaku::haptics
