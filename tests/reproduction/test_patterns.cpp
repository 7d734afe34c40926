// docs/reproduction.md, "Patterns (a)-(d)": each claim of the outcome table that the simulation
// shows is checked here on the shipped scenes, with a margin on the measured value (noted beside
// each threshold). Claims that do not hold (e.g. "D1 smashes") are stated in the doc with the
// measurement that explains why; (a)'s measured outcome is checked as it is.
#include <gtest/gtest.h>

#include <string>

#include "config/scene_loader.hpp"
#include "pattern_metrics.hpp"

namespace kudaku {
namespace {

repro::Run load(const std::string& name) {
  return repro::Run(config::load_scene_file(std::string(KUDAKU_SOURCE_DIR) + "/config/scenes/" + name));
}

// (a) The paper: A1 goes through A2. Measured instead: A1 keeps its constant speed but knocks A2
// ahead of it, unbroken, faster than it follows (docs/reproduction.md explains why); tested so
// that a change of that result is seen.
TEST(PatternA, A1KeepsItsSpeedAndKnocksA2AheadUnbroken) {
  repro::Run r = load("pattern_a.yaml");
  r.advance_to(0.6);
  const auto m = repro::measure_a(r);
  // measured: A1 centre 117.5 mm (start -60 mm, 0.3 m/s), A2 centre 179.9 mm, 0.0 % broken
  EXPECT_NEAR(m.a1_center_x_m, 0.1175, 0.005);
  EXPECT_GT(m.a2_center_x_m, m.a1_center_x_m + 0.03);
  EXPECT_LT(m.a2_broken_fraction, 0.005);
  EXPECT_TRUE(r.world.all_finite());
}

// (b) B2 deforms while knocking B1 away; both break progressively, into pieces.
TEST(PatternB, BothBreakProgressivelyIntoPiecesAndB1IsKnockedAway) {
  repro::Run r = load("pattern_b.yaml");
  r.advance_to(0.05);
  const auto early = repro::measure_b(r);
  r.advance_to(0.2);
  const auto late = repro::measure_b(r);
  // measured at 0.05 s -> 0.2 s: 40.3 % -> 53.8 % broken each, 13 -> 19 fragments, largest 94 %
  EXPECT_GT(late.b1_broken, 0.45);
  EXPECT_GT(late.b2_broken, 0.45);
  EXPECT_GT(late.b1_broken, early.b1_broken + 0.08);
  EXPECT_GT(late.b2_broken, early.b2_broken + 0.08);
  EXPECT_GE(late.b1_fragments, 10u);
  EXPECT_LT(late.b1_largest_share, 0.97);
  // measured: B1 at -0.98 m/s (knocked ahead of B2, held at -1 m/s); B2's shape changed 18 mm RMS
  EXPECT_LT(late.b1_velocity_x, -0.8);
  EXPECT_GT(late.b2_shape_rms_m, 0.01);
}

// (c) C2 tilts, its far side lifts off the floor.
TEST(PatternC, C2TiltsAndItsFarCornerLiftsWhileTheNearCornerStaysDown) {
  repro::Run r = load("pattern_c.yaml");
  r.advance_to(0.6);  // the end of C1's drive
  const auto m = repro::measure_c(r);
  // measured: tilt 24.5 deg, far bottom corner +39.1 mm, near bottom corner 0.0 mm
  EXPECT_GT(m.c2_tilt_deg, 15.0);
  EXPECT_GT(m.far_corner_lift_m, 0.025);
  EXPECT_LT(m.near_corner_lift_m, 0.002);
}

// (d) D1 breaks up; D2 breaks, rotates and stays one piece with its shape mostly kept.
TEST(PatternD, D1BreaksUpWhileD2BreaksAndRotatesInOnePiece) {
  repro::Run r = load("pattern_d.yaml");
  r.advance_to(0.5);
  const auto m = repro::measure_d(r);
  // measured: D1 44.4 % broken, largest piece 80 % (disunion; the paper's "smash" is not reached)
  EXPECT_GT(m.d1_broken, 0.35);
  EXPECT_LT(m.d1_largest_share, 0.9);
  // measured: D2 25.5 % broken, 100 % in one piece, rotated 62 deg, shape change 4.1 mm RMS
  // (radius 40 mm, radius of gyration 31 mm)
  EXPECT_GT(m.d2_broken, 0.1);
  EXPECT_GT(m.d2_largest_share, 0.95);
  EXPECT_GT(m.d2_rotation_deg, 40.0);
  EXPECT_LT(m.d2_shape_rms_m, 0.0062);
}

}  // namespace
}  // namespace kudaku
