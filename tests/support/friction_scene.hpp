// The friction tests' rig (tests/core/test_friction.cpp, test_threads.cpp, tests/app/test_golden.cpp):
// a capsule tool held by a coupling over a firm box whose bottom layer a drive holds still, no
// floor and no gravity, and the tool's commanded motion: pressed into the middle of the top face,
// then slid along +x at constant height.
#pragma once

#include <algorithm>
#include <cmath>

#include "core/world.hpp"

namespace kudaku::test {

struct FrictionRig {
  static constexpr double kCouplingN_per_m = 300.0;
  static core::SceneDesc scene(double mu_s, double mu_d) {
    core::SceneDesc s;
    s.floor.enabled = false;
    s.contact.tool_stiffness_n_per_m = 2000;
    s.contact.tool_thickness_ratio = 0.0;  // the capsule itself
    core::BodyDesc box;
    box.name = "box";
    box.material = core::Material{1e-3, 800, 80, 0.1, 1.3, 1.6};
    box.material.friction_static = mu_s;
    box.material.friction_dynamic = mu_d;
    box.shape = core::Shape::box_by_masses(8, 6, 4);
    box.drive_handle_fraction = 0.25;  // the bottom layer, held still
    s.bodies.push_back(box);
    core::BodyDesc tool;
    tool.name = "tool";
    tool.material = core::Material{3e-4, 3000, 300, 0.1, 1.5, 2.0};
    tool.shape = core::Shape::capsule(0.01, 0.02);
    tool.position_m = start();
    tool.tool.enabled = true;
    tool.tool.stiffness_n_per_m = kCouplingN_per_m;
    tool.tool.damping_ns_per_m = 1.0;
    s.bodies.push_back(tool);
    return s;
  }
  // The box spans x in [-0.035, 0.04], y in [-0.023, 0.026] (layer orientation, spacing 0.01),
  // its origin a mass of the middle layer; its top layer, the flat top face, two layer heights
  // (L sqrt(2/3) each) above it. The capsule's tip is 0.02 below the tool's origin.
  static double top() { return 0.02 * std::sqrt(2.0 / 3.0); }
  static core::Vec3 start() { return {-0.008, 0.0013, top() + 0.02 + 0.002}; }
  /// The commanded position at tick k: down from 2 mm above the face to `depth` below it over
  /// 0.2 s, held 0.2 s, then along +x at `speed` for `slide` metres, then held.
  static core::Vec3 target(int k, double depth, double speed, double slide) {
    const double t = k * 1e-3;
    core::Vec3 p = start();
    const double down = 0.002 + depth;
    p.z() -= down * std::min(1.0, t / 0.2);
    if (t > 0.4) p.x() += std::min(slide, speed * (t - 0.4));
    return p;
  }
};

}  // namespace kudaku::test
