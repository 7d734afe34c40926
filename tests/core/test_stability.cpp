// The symplectic Euler stability bound (core/model_compile.cpp, stability_bound; docs/model.md,
// "Stability bound"): its value for the FCC lattice, the substeps it gives, that those keep stiff
// bodies stable, that a step far beyond it blows up, and that a fixed count below the limit is
// refused.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/world.hpp"
#include "friction_scene.hpp"

namespace kudaku::core {
namespace {

SceneDesc drop(double k1, int substeps = 0, bool allow_unstable = false) {
  SceneDesc s;
  s.solver.substeps = substeps;
  s.solver.allow_unstable = allow_unstable;
  BodyDesc b;
  b.name = "ball";
  b.material.k1_n_per_m = k1;
  b.material.k2_n_per_m = k1 / 100.0;
  b.material.yield_ratio = 1.5;  // elastic throughout: only the integrator can add energy
  b.material.break_ratio = 2.0;
  b.shape = Shape::sphere(0.04);
  b.position_m = Vec3(0, 0, 0.045);
  b.velocity_m_per_s = Vec3(0, 0, -0.6);
  s.bodies.push_back(b);
  return s;
}

// The largest mechanical energy over `steps`, as a multiple of the initial one (infinity for a
// state that is no longer finite).
double energy_growth(World& w, int steps) {
  const double e0 = w.kinetic_energy_j() + w.elastic_energy_j();
  double e_max = e0;
  for (int k = 0; k < steps; ++k) {
    w.step();
    if (!w.all_finite()) return std::numeric_limits<double>::infinity();
    e_max = std::max(e_max, w.kinetic_energy_j() + w.elastic_energy_j());
  }
  return e_max / e0;
}

// An interior FCC mass has 12 springs whose sum of k u u^T is 4 k I, so the bound is
// w_max^2 = 2 * 4 k / m = 8 k / m; the dashpots the same with gamma: beta_max = 8 gamma / m.
TEST(StabilityBound, IsSqrtEightKOverMForTheLattice) {
  for (double k1 : {45.0, 100.0, 400.0}) {
    const World w(drop(k1));
    const StabilityBound& b = w.model().stability;
    EXPECT_NEAR(b.omega_max_rad_per_s, std::sqrt(8.0 * k1 / 1e-4), 1e-6 * b.omega_max_rad_per_s) << k1;
    EXPECT_NEAR(b.damping_max_per_s, 8.0 * 0.01 / 1e-4, 1e-9) << k1;
    // The limit (h w)^2 + 2 h beta = 4 and the safety share's (s = 0.9 by default).
    const double h = b.substep_limit_s;
    EXPECT_NEAR(h * h * b.omega_max_rad_per_s * b.omega_max_rad_per_s + 2.0 * h * b.damping_max_per_s, 4.0, 1e-9);
    const double hs = b.substep_max_s;
    EXPECT_NEAR(hs * hs * b.omega_max_rad_per_s * b.omega_max_rad_per_s + 2.0 * hs * b.damping_max_per_s,
                4.0 * 0.9 * 0.9, 1e-9);
    EXPECT_EQ(w.model().substeps, b.substeps_required);
    EXPECT_LE(1e-3 / b.substeps_required, hs);
    EXPECT_GT(1e-3 / (b.substeps_required - 1), hs);
  }
}

// The paper's parameters need 2 substeps (k1 = 45 and 100 N/m); a stiffer lattice more.
TEST(StabilityBound, SubstepsOfThePapersMaterials) {
  EXPECT_EQ(World(drop(45.0)).model().substeps, 2);
  EXPECT_EQ(World(drop(100.0)).model().substeps, 2);
  EXPECT_EQ(World(drop(200.0)).model().substeps, 3);
  EXPECT_EQ(World(drop(400.0)).model().substeps, 4);
  EXPECT_EQ(World(drop(400.0)).model().stability.substeps_stable, 4);
}

// At the substeps the bound gives, the elastic drop of a stiff lattice keeps its energy (symplectic
// Euler oscillates about a nearby energy by O((h w)^2); the dashpots take energy out).
TEST(StabilityBound, TheDerivedSubstepsAreStable) {
  for (double k1 : {45.0, 100.0, 200.0, 400.0}) {
    World w(drop(k1));
    EXPECT_LT(energy_growth(w, 500), 1.05) << k1;  // measured at most 1.03
  }
}

// Far below the bound the step blows up, as a prototype of the model found for k1 = 400 N/m with
// 2 substeps (docs/model.md, "Stability bound"); one substep blows up the paper's k1 = 45 N/m.
TEST(StabilityBound, FarBelowItTheStepBlowsUp) {
  {
    World w(drop(400.0, 2, true));
    EXPECT_GT(energy_growth(w, 300), 10.0);
  }
  {
    World w(drop(45.0, 1, true));
    EXPECT_GT(energy_growth(w, 300), 10.0);
  }
}

TEST(StabilityBound, AFixedCountBelowTheLimitIsRefused) {
  try {
    World w(drop(400.0, 3));
    FAIL() << "3 substeps for k1 = 400 N/m were accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("solver.substeps"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(World(drop(400.0, 4)));
  EXPECT_EQ(World(drop(45.0, 7)).model().substeps, 7);
}

// A stiffness that would need more substeps than solver.max_substeps is refused with a message
// that says what to do; the implicit integrator takes it (e.g. the paper's literal gamma = 10).
TEST(StabilityBound, TooStiffForTheCapIsRefused) {
  SceneDesc s = drop(45.0);
  s.bodies[0].material.gamma_ns_per_m = 10.0;
  try {
    World w(s);
    FAIL() << "gamma = 10 N s/m was accepted by the symplectic integrator";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("solver.integrator: implicit"), std::string::npos) << e.what();
  }
  s.solver.integrator = Integrator::kImplicit;
  World w(s);
  EXPECT_EQ(w.model().substeps, 1);
  for (int k = 0; k < 50; ++k) w.step();
  EXPECT_TRUE(w.all_finite());
}

// A haptic tool's coupling and contact springs enter the bound: the same block needs more
// substeps with a tool beside it.
TEST(StabilityBound, ToolCouplingAndContactsEnterTheBound) {
  SceneDesc s = drop(45.0);
  const int without = World(s).model().substeps;
  BodyDesc tool;
  tool.name = "tool";
  tool.material.k1_n_per_m = 200.0;
  tool.shape = Shape::capsule(0.01, 0.04);
  tool.position_m = Vec3(0.1, 0, 0.1);
  tool.tool.enabled = true;
  s.bodies.push_back(tool);
  const World w(s);
  EXPECT_GT(w.model().substeps, without);
  // w^2 of a body mass touched by the allowance of three contact springs of 500 N/m at least.
  EXPECT_GE(w.model().stability.omega_max_rad_per_s, std::sqrt(2.0 * 3.0 * 500.0 / 1e-4));
}

// The friction's stick joins a face to the handle's centroid: the bound charges it to the touched
// body's masses and to each handle mass by its share 2 / n_h (docs/model.md, "Stability bound"),
// not to every tool mass, so friction costs the rig at most a third more substeps (measured 10
// against 9; charged to every mass as before, 14); and at that count a
// stiff coupling (the Falcon's 2000 N/m) dragging the tool through stick-slip stays bounded.
TEST(StabilityBound, TheFrictionStickIsChargedToTheHandleByItsShare) {
  SceneDesc none = test::FrictionRig::scene(0.0, 0.0);
  SceneDesc with = test::FrictionRig::scene(0.9, 0.3);
  none.bodies[1].tool.stiffness_n_per_m = with.bodies[1].tool.stiffness_n_per_m = 2000.0;
  const int without = World(none).model().substeps;
  World w(with);
  EXPECT_GT(w.model().friction_anchor_count(), 0u);
  EXPECT_LE(3 * w.model().substeps, 4 * without);
  double largest = 0;
  for (int k = 0; k < 2000; ++k) {
    // Pressed 4 mm, then dragged to and fro along x at 5 cm/s (stick-slip at mu_s 3 mu_d).
    Vec3 p = test::FrictionRig::target(k, 0.004, 0.0, 0.0);
    if (k > 400) p.x() += 0.01 * std::sin(5.0 * (k - 400) * 1e-3);
    w.set_tool_target(0, p, Quat::Identity());
    w.step();
    double e = 0;
    for (Index i = 0; i < w.model().mass_count(); ++i) {
      e += 0.5 * w.model().mass_kg[i] * w.state().velocity_m_per_s[i].squaredNorm();
    }
    largest = std::max(largest, e);
  }
  EXPECT_TRUE(w.all_finite());
  // The tool (about 6 g) moving at the aim's 5 cm/s has some 10 uJ; an unstable step grows without
  // bound.
  EXPECT_LT(largest, 1e-3);
  EXPECT_GT(w.tool_wrench(0).force_n.z(), 0.1);  // still pressing
}

}  // namespace
}  // namespace kudaku::core
