// A scene with every kind of state (a body breaking on the floor, one driven by its centre of
// mass into it, a haptic tool with tool contacts), and a run that commands the tool down into it:
// for the tests of the state list, its restore and its snapshot (tests/core/test_state.cpp,
// tests/verify/test_world_snapshot.cpp).
#pragma once

#include <string>

#include "core/world.hpp"

namespace kudaku::test {

inline core::BodyDesc ball(const std::string& name, double r, double yp, double bp,
                           const core::Vec3& pos, const core::Vec3& vel) {
  core::BodyDesc b;
  b.name = name;
  b.material.yield_ratio = yp;
  b.material.break_ratio = bp;
  b.shape = core::Shape::sphere(r);
  b.position_m = pos;
  b.velocity_m_per_s = vel;
  return b;
}

inline core::SceneDesc busy_scene(core::Integrator integrator) {
  using core::Vec3;
  core::SceneDesc s;
  s.solver.integrator = integrator;
  s.bodies.push_back(ball("ball", 0.03, 1.01, 1.04, Vec3(0, 0, 0.035), Vec3(0, 0, -0.6)));
  core::BodyDesc pusher = ball("pusher", 0.02, 1.02, 1.05, Vec3(0.06, 0, 0.03), Vec3(-0.4, 0, 0));
  pusher.drive_center_of_mass = true;
  pusher.drive_velocity_m_per_s = Vec3(-0.4, 0, 0);
  pusher.drive_duration_s = 0.05;
  s.bodies.push_back(pusher);
  core::BodyDesc tool;
  tool.name = "tool";
  tool.material.k1_n_per_m = 200.0;
  tool.material.yield_ratio = 1.5;
  tool.material.break_ratio = 2.0;
  tool.shape = core::Shape::capsule(0.01, 0.03);
  tool.position_m = Vec3(-0.01, 0.0, 0.09);
  tool.tool.enabled = true;
  s.bodies.push_back(tool);
  return s;
}

// Steps with the tool commanded down into the ball.
inline void run(core::World& w, int steps) {
  for (int k = 0; k < steps; ++k) {
    const double t = 1e-3 * static_cast<double>(w.state().tick + 1);
    w.set_tool_target(0, core::Vec3(-0.01, 0.0, 0.09 - 0.2 * t), core::Quat::Identity());
    w.step();
  }
}

}  // namespace kudaku::test
