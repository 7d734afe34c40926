// The virtual coupling of a haptic tool (core/world.hpp, ToolCouplingDesc).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/world.hpp"

namespace kudaku::core {
namespace {

// A capsule tool pointing down (-z) above a box resting on the floor.
SceneDesc tool_over_box(double tool_z) {
  SceneDesc s;
  BodyDesc box;
  box.name = "box";
  box.material.yield_ratio = 1.5;
  box.material.break_ratio = 2.0;
  box.shape = Shape::box_by_masses(6, 6, 4);
  box.position_m = Vec3(0, 0, 0.0081650);  // bottom layer (one layer below the origin) on the floor
  s.bodies.push_back(box);
  BodyDesc tool;
  tool.name = "tool";
  tool.material.yield_ratio = 1.5;
  tool.material.break_ratio = 2.0;
  tool.material.k1_n_per_m = 200.0;
  tool.shape = Shape::capsule(0.01, 0.04);
  // Off the lattice's symmetry lines, as a hand would be.
  tool.position_m = Vec3(0.0021, -0.0013, tool_z);
  tool.tool.enabled = true;
  s.bodies.push_back(tool);
  return s;
}

double box_top(const World& w) {
  const BodyStats st = w.body_stats(0);
  return st.bounds_max_m.z();
}

TEST(Tool, AtRestInFreeSpaceTheForceIsZero) {
  World w(tool_over_box(0.2));
  for (int k = 0; k < 100; ++k) w.step();
  EXPECT_LT(w.tool_wrench(0).force_n.norm(), 1e-12);
  EXPECT_LT(w.tool_wrench(0).torque_nm.norm(), 1e-12);
  EXPECT_EQ(w.tool_wrench(0).contacts, 0u);
}

TEST(Tool, FollowsACommandedMotionInFreeSpace) {
  World w(tool_over_box(0.2));
  const Vec3 start = w.state().tool_target_position_m[0];
  for (int k = 1; k <= 200; ++k) {
    w.set_tool_target(0, start + Vec3(0.1 * k * 1e-3, 0, 0), Quat::Identity());  // 0.1 m/s
    w.step();
  }
  const BodyStats st = w.body_stats(1);
  EXPECT_NEAR(st.velocity_m_per_s.x(), 0.1, 0.01);
  EXPECT_NEAR(st.center_of_mass_m.x() - start.x(), 0.02, 0.002);
  // Small in free space: it only drags the tool's own inertia and damping along.
  EXPECT_LT(w.tool_wrench(0).force_n.norm(), 0.05);
}

// Lower the tool into the box to a depth below the box's top and hold; return the settled force.
// surface: the capsule's surface contact (the default), else the mass contact springs.
Vec3 settled_force(double depth_m, bool surface) {
  SceneDesc s = tool_over_box(0.2);
  s.contact.tool_surface = surface;
  // Clamped by its bottom layer: on the frictionless floor a frictionless tool cannot hold the
  // box, which slides away from under it at the smallest sideways push.
  s.bodies[0].drive_handle_fraction = 0.25;
  World probe(s);
  EXPECT_NEAR(probe.body_stats(0).bounds_min_m.z(), 0.0, 1e-6);
  const double top = box_top(probe);
  // Where the tool touches the box's top layer: its capsule's tip (radius 10 mm, 20 mm below the
  // origin to the lower sphere's centre) the contact thickness above it; with the springs, where its lowest mass would be
  // level with it (a mass resting in the hollow of a face is d_c from the face's masses).
  const double below_origin = surface ? 0.03 + probe.model().tool_contact_thickness_m
                                      : 0.2 - probe.body_stats(1).bounds_min_m.z();
  const double z_touch = top + below_origin;
  s.bodies[1].position_m.z() = z_touch + 0.005;
  World w(s);
  const Vec3 start = w.state().tool_target_position_m[0];
  const double target_z = z_touch - depth_m;  // commanded depth below the top layer
  double z = start.z();
  for (int k = 0; k < 1500; ++k) {
    z = std::max(target_z, z - 0.05e-3);  // down at 0.05 m/s, then hold
    w.set_tool_target(0, Vec3(start.x(), start.y(), z), Quat::Identity());
    w.step();
  }
  return w.tool_wrench(0).force_n;
}

TEST(Tool, InContactTheForcePushesBackAndGrowsWithDepth) {
  for (const bool surface : {true, false}) {
    const Vec3 f1 = settled_force(0.003, surface);
    const Vec3 f2 = settled_force(0.006, surface);
    // Against the penetration direction (the tool went down: the device is pushed up).
    EXPECT_GT(f1.z(), 0.0) << surface;
    EXPECT_GT(f2.z(), f1.z()) << surface;
    EXPECT_GT(f2.z(), 2.0 * std::abs(f2.x())) << surface;
    EXPECT_GT(f2.z(), 2.0 * std::abs(f2.y())) << surface;
  }
}

// Beyond the device's clamp (docs/haptics.md, "Beyond the clamp"): with tool.max_force the
// coupling's total force saturates there, so a pose commanded 40 mm into a firm block (the hand
// going on past the clamp) presses it with at most that force and the tool stays on its face;
// without the limit the same command drives the tool through the block.
TEST(Tool, TheCouplingSaturatesAtItsMaxForceSoThePoseCannotDriveTheToolThrough) {
  const auto press = [](double max_force, double* lowest_tool_z, double* top) {
    SceneDesc s = tool_over_box(0.2);
    s.bodies[0].material.k1_n_per_m = 800.0;
    s.bodies[0].material.mass_kg = 1e-3;
    s.bodies[0].material.gamma_ns_per_m = 0.1;
    s.bodies[0].drive_handle_fraction = 0.25;
    s.bodies[1].tool.max_force_n = max_force;
    World probe(s);
    *top = box_top(probe);
    const double z_touch = *top + 0.03 + probe.model().tool_contact_thickness_m;
    s.bodies[1].position_m.z() = z_touch + 0.002;
    World w(s);
    const Vec3 start = w.state().tool_target_position_m[0];
    double z = start.z(), peak = 0;
    for (int k = 0; k < 2500; ++k) {
      z = std::max(z_touch - 0.04, z - 0.02e-3);  // down at 0.02 m/s, then hold
      w.set_tool_target(0, Vec3(start.x(), start.y(), z), Quat::Identity());
      w.step();
      peak = std::max(peak, w.tool_wrench(0).force_n.norm());
    }
    *lowest_tool_z = w.body_stats(1).bounds_min_m.z();
    EXPECT_TRUE(w.all_finite());
    return peak;
  };
  double lowest = 0, top = 0;
  const double limited = press(1.5, &lowest, &top);
  EXPECT_LE(limited, 1.5 * (1 + 1e-9));
  EXPECT_GT(limited, 1.4);
  EXPECT_GT(lowest, top - 0.005);  // the tool's lowest mass stays above the (dented) top layer
  // The check can fail: unlimited, the coupling pushes harder and further in.
  double lowest_free = 0;
  const double free = press(0.0, &lowest_free, &top);
  EXPECT_GT(free, 3.0);
  EXPECT_LT(lowest_free, lowest - 0.002);
}

// The force the device renders stays smooth while the tool presses into the block at a steady
// 0.05 m/s (the live demo's poke): no change between two ticks above 0.05 N, a twentieth of the
// default device profile's rate limit (1000 N/s, 1 N a tick). Measured: 0.020 N with symplectic
// Euler (6 substeps; the block vibrates on the elastic floor at about 90 Hz), 0.009 N with
// implicit Euler (which damps that vibration numerically); the largest force about 0.24 N (the
// mass contact springs; implicit Euler keeps them). With the capsule's surface contact (symplectic)
// the tool no longer skids off the face and presses on until the block breaks, at about 0.8 N
// after 570 ticks: up to the first break the largest change between two ticks is 0.073 N (the
// block ringing on the elastic floor as the contact patch grows), still a fourteenth of the rate
// limit; a break is a step in the force, as it should be.
TEST(Tool, TheForceStaysSmoothWhilePressing) {
  for (const Integrator integrator : {Integrator::kSymplectic, Integrator::kImplicit}) {
    SceneDesc s = tool_over_box(0.07);
    s.solver.integrator = integrator;
    s.bodies[0].material.yield_ratio = 1.2;  // the poke block's material
    s.bodies[0].material.break_ratio = 1.4;
    s.bodies[1].tool.stiffness_n_per_m = 300.0;
    s.bodies[1].tool.damping_ns_per_m = 1.0;
    World w(s);
    const Vec3 start = w.state().tool_target_position_m[0];
    Vec3 prev = Vec3::Zero();
    double step_max = 0.0, force_max = 0.0;
    for (int k = 0; k < 590; ++k) {
      w.set_tool_target(0, start - Vec3(0, 0, 0.05e-3 * (k + 1)), Quat::Identity());
      w.step();
      if (!w.broken_last_step().empty()) break;
      const Vec3 f = w.tool_wrench(0).force_n;
      step_max = std::max(step_max, (f - prev).norm());
      force_max = std::max(force_max, f.norm());
      prev = f;
    }
    EXPECT_GT(force_max, 0.1) << integrator_name(integrator) << ": the tool should have pressed the block";
    EXPECT_LT(step_max, 0.08) << integrator_name(integrator);
    EXPECT_TRUE(w.all_finite());
  }
}


// A tool brought down from 15 cm above the box at 0.1 m/s: the tool moves as one piece, so its
// blocks' own displacement bounds do not grow, and at the contact list's build its blocks were no
// neighbours of the box's. It must still meet the box and push back, exactly as with a list
// rebuilt every substep (skin 0).
TEST(Tool, ATouchFromFarAboveIsFeltAsWithAListRebuiltEverySubstep) {
  SceneDesc s = tool_over_box(0.2);
  World probe(s);
  const double top = box_top(probe);
  const double below_origin = 0.2 - probe.body_stats(1).bounds_min_m.z();
  const double z_touch = top + below_origin;
  ASSERT_GT(0.2 - z_touch, 0.1) << "the tool should start far above the box";
  World w(s);
  s.contact.skin_ratio = 0.0;
  World ref(s);
  const Vec3 start = w.state().tool_target_position_m[0];
  double force_max = 0.0;
  for (int k = 1; k <= 1700; ++k) {
    const double z = std::max(z_touch - 0.004, start.z() - 0.1e-3 * k);  // down at 0.1 m/s, hold 4 mm in
    w.set_tool_target(0, Vec3(start.x(), start.y(), z), Quat::Identity());
    ref.set_tool_target(0, Vec3(start.x(), start.y(), z), Quat::Identity());
    w.step();
    ref.step();
    ASSERT_TRUE(w.state() == ref.state()) << "step " << k;
    force_max = std::max(force_max, w.tool_wrench(0).force_n.z());
  }
  EXPECT_GT(force_max, 0.05) << "the box should push the tool back";
}

}  // namespace
}  // namespace kudaku::core
