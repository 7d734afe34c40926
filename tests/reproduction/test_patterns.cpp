// docs/reproduction.md, "Patterns (a)-(d)": each claim of the outcome table that the simulation
// shows is checked here on the shipped scenes, with a margin on the measured value (noted beside
// each threshold). Claims that do not hold (e.g. "D1 smashes") are stated in the doc, not here.
#include <gtest/gtest.h>

#include <string>

#include "config/scene_loader.hpp"
#include "pattern_metrics.hpp"

namespace kudaku {
namespace {

repro::Run load(const std::string& name) {
  return repro::Run(config::load_scene_file(std::string(KUDAKU_SOURCE_DIR) + "/config/scenes/" + name));
}

TEST(PatternA, A1ComesOutThroughA2sFarSide) {
  repro::Run r = load("pattern_a.yaml");
  r.advance_to(0.6);
  const auto m = repro::measure_a(r);
  // measured: A1 centre 120.0 mm, A2 far side 104.2 mm
  EXPECT_GT(m.a1_center_x_m, m.a2_far_x_m + 0.005) << m.a1_center_x_m << " vs " << m.a2_far_x_m;
  EXPECT_TRUE(r.world.all_finite());
}

TEST(PatternB, BothBreakProgressivelyAndB1IsKnockedAway) {
  repro::Run r = load("pattern_b.yaml");
  r.advance_to(0.05);
  const auto early = repro::measure_b(r);
  r.advance_to(0.2);
  const auto late = repro::measure_b(r);
  // measured at 0.05 s -> 0.2 s: B1 19.9 % -> 31.6 % broken, B2 14.0 % -> 25.0 %
  EXPECT_GT(late.b1_broken, 0.15);
  EXPECT_GT(late.b2_broken, 0.15);
  EXPECT_GT(late.b1_broken, early.b1_broken + 0.04);
  EXPECT_GT(late.b2_broken, early.b2_broken + 0.04);
  // measured: B1 moves at -1.00 m/s (pushed ahead of B2); B2 changed shape by 10.9 mm RMS
  EXPECT_LT(late.b1_velocity_x, -0.7);
  EXPECT_GT(late.b2_shape_rms_m, 0.005);
}

TEST(PatternC, C2TiltsAndItsFarCornerLiftsWhileTheNearCornerStaysDown) {
  repro::Run r = load("pattern_c.yaml");
  r.advance_to(0.6);  // the end of C1's drive
  const auto m = repro::measure_c(r);
  // measured: tilt 9.9 deg, far bottom corner +13.9 mm, near bottom corner 0.0 mm, 0.3 % broken
  EXPECT_GT(m.c2_tilt_deg, 5.0);
  EXPECT_GT(m.far_corner_lift_m, 0.007);
  EXPECT_LT(m.near_corner_lift_m, 0.002);
  EXPECT_GT(m.c2_broken, 0.0);
}

TEST(PatternD, D2CracksAndRotatesKeepingItsShapeWhileD1BreaksUp) {
  repro::Run r = load("pattern_d.yaml");
  r.advance_to(0.5);
  const auto m = repro::measure_d(r);
  // measured: D2 crack, 97 % in one piece, rotated 47.7 deg, shape change 3.5 mm RMS (radius 40 mm)
  EXPECT_EQ(m.d2_class, "crack");
  EXPECT_GT(m.d2_largest_share, 0.9);
  EXPECT_GT(m.d2_rotation_deg, 25.0);
  EXPECT_LT(m.d2_shape_rms_m, 0.007);
  // measured: D1 36 % broken, largest piece 88 % (disunion; the paper's "smash" is not reached)
  EXPECT_GT(m.d1_broken, 0.25);
  EXPECT_LT(m.d1_largest_share, 0.95);
}

}  // namespace
}  // namespace kudaku
