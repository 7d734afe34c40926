// The motion generators: positions at chosen times, speeds, depths, continuity, validation.
#include "tool/motion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace kudaku::tool {
namespace {

constexpr double kTol = 1e-12;

void expect_near(Vec3 a, Vec3 b, double tol = 1e-9) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

// Largest jump between samples dt apart over [0, T]; for continuity and speed bounds.
double max_step(const Motion& m, double T, double dt) {
  double worst = 0;
  Vec3 prev = m.at(0).position;
  for (double t = dt; t <= T + dt; t += dt) {
    const Vec3 p = m.at(t).position;
    worst = std::max(worst, client::norm(p - prev));
    prev = p;
  }
  return worst;
}

TEST(Motion, PokeApproachesAtSpeedToDepthAndRetracts) {
  PokeParams p;
  p.start = {0, 0, 0.05};
  p.target = {0, 0, 0.01};
  p.depth = 0.004;
  p.speed = 0.02;
  p.retract_speed = 0.04;
  p.dwell = 0.1;
  p.pause = 0.2;
  p.repeat = 2;
  const auto m = make_poke(p);
  // Path length 0.04 + 0.004 = 0.044 m: approach 2.2 s, dwell 0.1 s, retract 1.1 s, pause 0.2 s.
  const double cycle = 2.2 + 0.1 + 1.1 + 0.2;
  EXPECT_NEAR(m->duration(), 2 * cycle - 0.2, kTol);
  expect_near(m->at(0).position, {0, 0, 0.05});
  EXPECT_STREQ(m->at(0).phase, "approach");
  expect_near(m->at(1.0).position, {0, 0, 0.05 - 0.02});           // speed 0.02 m/s
  expect_near(m->at(2.0).position, {0, 0, 0.01});                  // at the target after 2 s
  expect_near(m->at(2.2).position, {0, 0, 0.006});                 // depth 4 mm past it
  EXPECT_STREQ(m->at(2.25).phase, "dwell");
  expect_near(m->at(2.25).position, {0, 0, 0.006});
  expect_near(m->at(2.3 + 0.5).position, {0, 0, 0.006 + 0.04 * 0.5});  // retract speed
  EXPECT_STREQ(m->at(2.3 + 0.5).phase, "retract");
  expect_near(m->at(3.5).position, {0, 0, 0.05});
  EXPECT_STREQ(m->at(3.5).phase, "pause");
  // Second poke repeats the first.
  expect_near(m->at(cycle + 1.0).position, m->at(1.0).position);
  EXPECT_FALSE(m->at(m->duration() - 1e-6).done);
  EXPECT_TRUE(m->at(m->duration()).done);
  expect_near(m->at(100).position, p.start);
  // The deepest point over the run is exactly the depth past the target.
  double zmin = 1;
  for (double t = 0; t < m->duration(); t += 1e-3) zmin = std::min(zmin, m->at(t).position.z);
  EXPECT_NEAR(zmin, 0.006, 1e-9);
}

TEST(Motion, PokeIsContinuousAndRespectsItsSpeeds) {
  PokeParams p;
  p.start = {0.01, -0.02, 0.03};
  p.target = {0.0, 0.0, 0.0};
  p.speed = 0.05;
  p.retract_speed = 0.1;
  const auto m = make_poke(p);
  const double dt = 1e-3;
  // Never faster than the faster speed (plus rounding): continuous, no jumps.
  EXPECT_LE(max_step(*m, m->duration(), dt), 0.1 * dt * (1 + 1e-9));
  // Moves along the start -> target line.
  const Vec3 d = p.target - p.start;
  const Vec3 q = m->at(0.3).position - p.start;
  EXPECT_NEAR(client::norm(client::cross(d, q)), 0.0, 1e-12);
}

TEST(Motion, PokeValidatesItsParameters) {
  PokeParams p;
  p.speed = 0;
  EXPECT_THROW(make_poke(p), std::invalid_argument);
  p = {};
  p.target = p.start;
  EXPECT_THROW(make_poke(p), std::invalid_argument);
  p = {};
  p.depth = -0.001;
  EXPECT_THROW(make_poke(p), std::invalid_argument);
  p = {};
  p.repeat = 0;
  EXPECT_THROW(make_poke(p), std::invalid_argument);
  p = {};
  p.orientation = {0, 0, 0, 0};
  EXPECT_THROW(make_poke(p), std::invalid_argument);
  p = {};
  p.start.x = std::nan("");
  EXPECT_THROW(make_poke(p), std::invalid_argument);
  try {
    PokeParams bad;
    bad.speed = -1;
    make_poke(bad);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--speed"), std::string::npos) << e.what();
  }
}

TEST(Motion, OrientationIsNormalized) {
  PokeParams p;
  p.orientation = {2, 0, 0, 0};
  const Quat q = make_poke(p)->at(0).orientation;
  EXPECT_DOUBLE_EQ(q.w, 1.0);
}

TEST(Motion, PressHoldsAtDepthForTheHoldTime) {
  PressParams p;
  p.start = {0, 0, 0.02};
  p.target = {0, 0, 0};
  p.depth = 0.005;
  p.speed = 0.025;  // 0.025 m in 1 s
  p.hold = 1.5;
  const auto m = make_press(p);
  EXPECT_NEAR(m->duration(), 1.0 + 1.5 + 1.0, kTol);
  expect_near(m->at(0.5).position, {0, 0, 0.02 - 0.0125});
  for (double t : {1.0, 1.7, 2.49}) {
    expect_near(m->at(t).position, {0, 0, -0.005});
    EXPECT_STREQ(m->at(t).phase, "hold");
  }
  expect_near(m->at(3.0).position, {0, 0, -0.005 + 0.0125});  // retracting for 0.5 s
  EXPECT_TRUE(m->at(3.5).done);
  expect_near(m->at(3.5).position, p.start);
}

TEST(Motion, CircleHasItsRadiusPeriodAndSpeed) {
  CircleParams p;
  p.centre = {0.1, 0.2, 0.3};
  p.radius = 0.02;
  p.period = 2.0;
  p.turns = 2;
  const auto m = make_circle(p);
  EXPECT_NEAR(m->duration(), 4.0, kTol);
  expect_near(m->at(0).position, {0.12, 0.2, 0.3});
  expect_near(m->at(0.5).position, {0.1, 0.22, 0.3});   // quarter turn, counter-clockwise
  expect_near(m->at(1.0).position, {0.08, 0.2, 0.3});
  expect_near(m->at(2.0).position, m->at(0).position);  // one period later
  for (double t = 0; t < 4; t += 0.013)
    EXPECT_NEAR(client::norm(m->at(t).position - p.centre), p.radius, 1e-12);
  const double dt = 1e-4;
  const double speed = client::norm(m->at(0.7 + dt).position - m->at(0.7).position) / dt;
  EXPECT_NEAR(speed, 2 * std::numbers::pi * 0.02 / 2.0, 1e-6);
  EXPECT_TRUE(m->at(4.0).done);
  EXPECT_FALSE(m->at(3.99).done);
}

TEST(Motion, CircleInATiltedPlaneStaysInIt) {
  CircleParams p;
  p.normal = {1, 0, 0};  // the circle lies in the y-z plane
  const auto m = make_circle(p);
  EXPECT_EQ(m->duration(), kForever);
  for (double t = 0; t < 2; t += 0.1) EXPECT_NEAR(m->at(t).position.x, p.centre.x, 1e-15);
  EXPECT_FALSE(m->at(1e6).done);
  p.normal = {0, 0, 0};
  EXPECT_THROW(make_circle(p), std::invalid_argument);
  p = {};
  p.radius = 0;
  EXPECT_THROW(make_circle(p), std::invalid_argument);
}

TEST(Motion, SweepIsATriangleWaveAtItsSpeed) {
  SweepParams p;
  p.from = {-0.03, 0, 0.01};
  p.to = {0.03, 0, 0.01};
  p.speed = 0.02;  // 0.06 m: 3 s a leg
  p.cycles = 2;
  const auto m = make_sweep(p);
  EXPECT_NEAR(m->duration(), 12.0, kTol);
  expect_near(m->at(0).position, p.from);
  expect_near(m->at(1.5).position, {0, 0, 0.01});
  expect_near(m->at(3.0).position, p.to);
  expect_near(m->at(4.5).position, {0, 0, 0.01});
  EXPECT_STREQ(m->at(4.5).phase, "back");
  expect_near(m->at(6.0).position, p.from);
  expect_near(m->at(7.5).position, {0, 0, 0.01});
  EXPECT_LE(max_step(*m, 12.0, 1e-3), 0.02 * 1e-3 * (1 + 1e-6));
  EXPECT_TRUE(m->at(12.0).done);
  expect_near(m->at(12.0).position, p.from);
}

TEST(Motion, HoldStays) {
  HoldParams p;
  p.position = {0.01, 0.02, 0.03};
  const auto m = make_hold(p);
  expect_near(m->at(0).position, p.position);
  expect_near(m->at(1234.5).position, p.position);
  EXPECT_FALSE(m->at(1e9).done);
  p.duration = 2;
  EXPECT_TRUE(make_hold(p)->at(2).done);
}

TEST(Motion, NegativeTimeIsTheStart) {
  const auto m = make_poke({});
  expect_near(m->at(-1).position, m->at(0).position);
}

}  // namespace
}  // namespace kudaku::tool
