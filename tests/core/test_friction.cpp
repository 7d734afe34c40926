// Coulomb friction of the tool's surface contact (core/contact_tool_surface.cpp, docs/model.md,
// "Friction"): stick below mu_s N, slide at mu_d N, momentum, restore, release.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/world.hpp"
#include "friction_scene.hpp"

namespace kudaku::core {
namespace {

using test::FrictionRig;

// Runs the rig's motion for `ticks` ticks; the device's force per tick.
std::vector<Vec3> run(World& w, int ticks, double depth, double speed, double slide, int from = 0) {
  std::vector<Vec3> f;
  for (int k = from; k < from + ticks; ++k) {
    w.set_tool_target(0, FrictionRig::target(k, depth, speed, slide), Quat::Identity());
    w.step();
    f.push_back(w.tool_wrench(0).force_n);
  }
  return f;
}

Vec3 tool_centroid(const World& w) { return w.body_stats(1).center_of_mass_m; }

TEST(Friction, TheRigPressesTheTopFace) {
  World w(FrictionRig::scene(0.0, 0.0));
  EXPECT_NEAR(w.body_stats(0).bounds_max_m.z(), FrictionRig::top(), 1e-12);
  EXPECT_EQ(w.model().friction_anchor_count(), 0u);  // frictionless: no anchors, no state
  EXPECT_TRUE(w.state().friction_face.empty());
  const std::vector<Vec3> f = run(w, 400, 0.004, 0.0, 0.0);
  EXPECT_GT(f.back().z(), 0.3);
  EXPECT_LT(f.back().z(), 1.5);
}

// Slid at constant height: the sideways force over the normal force is mu_d (within 5 %), after
// the static share has worn off; the frictionless contact has next to none.
double sliding_ratio(double mu_s, double mu_d, double speed) {
  World w(FrictionRig::scene(mu_s, mu_d));
  const double slide = 0.02;
  const int ticks = 400 + static_cast<int>(slide / speed * 1000.0);
  const std::vector<Vec3> f = run(w, ticks, 0.004, speed, slide);
  EXPECT_EQ(w.body_stats(0).broken, 0u);
  // The second half of the slide.
  double lateral = 0, normal = 0;
  for (int k = 400 + (ticks - 400) / 2; k < ticks; ++k) {
    lateral += -f[static_cast<std::size_t>(k)].x();
    normal += f[static_cast<std::size_t>(k)].z();
  }
  EXPECT_GT(normal / (ticks - 400) * 2, 0.3);
  return lateral / normal;
}

TEST(Friction, SlidesAtTheDynamicCoefficient) {
  for (const double mu : {0.2, 0.6}) {
    const double r = sliding_ratio(mu * 1.25, mu, 0.01);
    EXPECT_NEAR(r, mu, 0.05 * mu) << "mu_d " << mu;
  }
  EXPECT_LT(std::abs(sliding_ratio(0.0, 0.0, 0.01)), 0.02);
}

// Pressed, then pulled sideways by the coupling with a force below mu_s N: the anchor holds and
// the tool stays (within the stick spring's stretch); above it, it slides.
struct Pull {
  double moved_m = 0;   // the tool's sideways travel after the pull
  bool held = false;    // the anchor's face and weights never changed
  double ratio = 0;     // sideways over normal force, at the end
};
Pull pull(double share_of_static) {
  const double mu_s = 0.6, mu_d = 0.4;
  World w(FrictionRig::scene(mu_s, mu_d));
  const std::vector<Vec3> f = run(w, 400, 0.004, 0.0, 0.0);
  const double normal = f.back().z();
  EXPECT_NE(w.state().friction_face[0], kNoAnchor);
  const std::uint64_t face = w.state().friction_face[0];
  const Vec3 bary = w.state().friction_body_point[0];
  const Vec3 before = tool_centroid(w);
  // The target offset along +x whose coupling force is that share of mu_s N.
  const double offset = share_of_static * mu_s * normal / FrictionRig::kCouplingN_per_m;
  Pull p;
  p.held = true;
  Vec3 last = Vec3::Zero();
  for (int k = 0; k < 600; ++k) {
    Vec3 t = FrictionRig::target(400, 0.004, 0.0, 0.0);
    t.x() += offset * std::min(1.0, k / 100.0);
    w.set_tool_target(0, t, Quat::Identity());
    w.step();
    last = w.tool_wrench(0).force_n;
    p.held = p.held && w.state().friction_face[0] == face && w.state().friction_body_point[0] == bary;
  }
  p.moved_m = tool_centroid(w).x() - before.x();
  p.ratio = -last.x() / last.z();
  return p;
}

TEST(Friction, SticksBelowTheStaticCoefficientAndSlidesAboveIt) {
  // The target offset whose coupling pull would be mu_s N: the tool gives a little (the stick
  // spring's stretch, 0.36 N / 2000 N/m = 0.18 mm, and the box's top bending with it), so the pull
  // settles at 0.46 N: above mu_d N, below mu_s N, and held.
  const Pull below = pull(1.0);
  EXPECT_TRUE(below.held);
  EXPECT_LT(below.moved_m, 0.0006);
  EXPECT_GT(below.ratio, 0.4 * 1.05);
  EXPECT_LT(below.ratio, 0.6);
  // 1.6 times that: it slides (the anchor moves) until the coupling's pull falls below the limit,
  // about a millimetre further, and sticks again.
  const Pull above = pull(1.6);
  EXPECT_FALSE(above.held);
  EXPECT_GT(above.moved_m, 0.001);
  EXPECT_LE(above.ratio, 0.6 * 1.0001);
}

// Friction 0 is the frictionless contact, bit for bit: a material with friction on a body the
// tool never touches changes nothing of the rest of the state.
TEST(Friction, ZeroFrictionChangesNothing) {
  SceneDesc far = FrictionRig::scene(0.0, 0.0);
  BodyDesc other = far.bodies[0];
  other.name = "far";
  other.drive_handle_fraction = 0.0;
  other.shape = Shape::box_by_masses(2, 2, 2);
  other.position_m = Vec3(1.0, 1.0, 1.0);
  other.material.friction_static = 0.5;
  other.material.friction_dynamic = 0.3;
  far.bodies.push_back(other);
  SceneDesc none = far;
  none.bodies[2].material.friction_static = 0.0;
  none.bodies[2].material.friction_dynamic = 0.0;
  // With friction the stability bound allows for the stick spring (more substeps): both at the
  // same count.
  none.solver.substeps = World(far).model().substeps;
  far.solver.substeps = none.solver.substeps;
  World a(far), b(none);
  EXPECT_GT(a.model().friction_anchor_count(), 0u);
  EXPECT_EQ(b.model().friction_anchor_count(), 0u);
  run(a, 800, 0.004, 0.02, 0.008);
  run(b, 800, 0.004, 0.02, 0.008);
  EXPECT_EQ(a.state().position_m, b.state().position_m);
  EXPECT_EQ(a.state().velocity_m_per_s, b.state().velocity_m_per_s);
  EXPECT_EQ(a.tool_wrench(0).force_n, b.tool_wrench(0).force_n);
  EXPECT_EQ(a.tool_wrench(0).torque_nm, b.tool_wrench(0).torque_nm);
  // ... and the frictionless box felt no sideways force to speak of.
  EXPECT_LT(std::abs(b.tool_wrench(0).force_n.x()), 0.02 * b.tool_wrench(0).force_n.z());
}

// A tool thrown at the free box (no drive, no coupling, no floor, no gravity) at a slant: the
// friction's forces on the box's masses and on the tool's handle are opposite, so linear momentum
// is conserved, and the world's angular momentum changes by exactly the couple the device is told.
TEST(Friction, MomentumIsConservedThroughTheFriction) {
  auto scene = [](double mu) {
    SceneDesc s = FrictionRig::scene(mu, mu);
    s.bodies[0].drive_handle_fraction = 0.0;
    s.bodies[1].tool.stiffness_n_per_m = 0.0;
    s.bodies[1].tool.damping_ns_per_m = 0.0;
    s.bodies[1].position_m = Vec3(0.0013, 0.0013, FrictionRig::top() + 0.02 + 0.001);
    s.bodies[1].velocity_m_per_s = Vec3(0.2, -0.1, -0.3);
    return s;
  };
  World w(scene(0.5));
  auto angular = [&] {
    Vec3 l = Vec3::Zero();
    for (Index i = 0; i < w.model().mass_count(); ++i) {
      l += w.model().mass_kg[i] * w.state().position_m[i].cross(w.state().velocity_m_per_s[i]);
    }
    return l;
  };
  const Vec3 p0 = w.linear_momentum(), l0 = angular();
  Vec3 couple = Vec3::Zero();
  int anchored = 0;
  for (int k = 0; k < 60; ++k) {
    w.step();
    couple += w.model().dt_s * w.tool_wrench(0).torque_nm;
    anchored += w.state().friction_face[0] != kNoAnchor;
  }
  EXPECT_GT(anchored, 3);
  EXPECT_LT((w.linear_momentum() - p0).norm(), 1e-15);
  EXPECT_GT(couple.norm(), 1e-9);
  EXPECT_LT((angular() - l0 + couple).norm(), 1e-15);
  // The friction took sideways momentum from the tool: it leaves slower along x than without.
  World ice(scene(0.0));
  for (int k = 0; k < 60; ++k) ice.step();
  EXPECT_LT(w.body_stats(1).velocity_m_per_s.x(), ice.body_stats(1).velocity_m_per_s.x() - 0.01);
}

// The anchors are state: a world restored mid-slide steps on to the same bits; and a restored
// state without them (or with a face past the model's) is refused.
TEST(Friction, ARestoredWorldContinuesBitIdentically) {
  const SceneDesc s = FrictionRig::scene(0.6, 0.4);
  World a(s);
  run(a, 700, 0.004, 0.01, 0.01);
  ASSERT_NE(a.state().friction_face[0], kNoAnchor);
  const State saved = a.state();
  run(a, 500, 0.004, 0.01, 0.01, 700);
  World b(s);
  b.set_state(saved);
  run(b, 500, 0.004, 0.01, 0.01, 700);
  EXPECT_EQ(first_difference(a.state(), b.state()), "");
  // Without the anchors (as if they were not state) the continuation differs.
  World c(s);
  State released = saved;
  released.friction_face[0] = kNoAnchor;
  c.set_state(released);
  run(c, 500, 0.004, 0.01, 0.01, 700);
  EXPECT_NE(first_difference(a.state(), c.state()), "");
  State bad = saved;
  bad.friction_face[0] = a.model().face_count();
  EXPECT_THROW(c.set_state(bad), std::invalid_argument);
  bad = saved;
  bad.friction_static_share[0] = 1.5;
  EXPECT_THROW(c.set_state(bad), std::invalid_argument);
  bad = saved;
  bad.friction_face.clear();
  EXPECT_THROW(c.set_state(bad), std::invalid_argument);
}

// Lifted off, the anchor is released, and the force falls to zero with the normal force, without
// a step: the largest change of the sideways force from a tick to the next stays small.
TEST(Friction, LiftingOffReleasesTheAnchorWithoutAForceStep) {
  World w(FrictionRig::scene(0.6, 0.4));
  std::vector<Vec3> f = run(w, 700, 0.004, 0.01, 0.01);
  ASSERT_NE(w.state().friction_face[0], kNoAnchor);
  double largest = 0;
  Vec3 prev = f.back();
  for (int k = 0; k < 400; ++k) {
    Vec3 t = FrictionRig::target(700, 0.004, 0.01, 0.01);
    t.z() += 0.01 * std::min(1.0, k / 300.0);
    w.set_tool_target(0, t, Quat::Identity());
    w.step();
    const Vec3 now = w.tool_wrench(0).force_n;
    largest = std::max(largest, std::abs(now.x() - prev.x()));
    prev = now;
  }
  EXPECT_EQ(w.state().friction_face[0], kNoAnchor);
  EXPECT_LT(std::abs(prev.x()), 1e-3);  // the tool's own swing in free space, no friction
  EXPECT_LT(largest, 0.02);
}

}  // namespace
}  // namespace kudaku::core
