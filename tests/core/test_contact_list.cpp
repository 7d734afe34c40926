// The contact list built at once or spread over substeps (core/contact_broad.cpp): a cache whose
// builds change the cost of a step, never its result.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "busy_scene.hpp"
#include "core/world.hpp"

namespace kudaku::core {
namespace {

struct BusyRun {
  std::vector<State> states;
  Index builds = 0, spread = 0, contacts = 0, tool_contacts = 0, broken = 0;
};

// The busy scene (a ball breaking on the floor, a driven body, a tool pressing into it) for
// `steps` steps, with the list built over `build_substeps` substeps on `threads` threads.
BusyRun run_busy(Integrator integrator, int build_substeps, int threads, int steps) {
  SceneDesc s = test::busy_scene(integrator);
  s.contact.build_substeps = build_substeps;
  WorldOptions o;
  o.threads = threads;
  o.parallel_min_masses = 0;  // split even this small scene, so each search runs in ranges
  World w(s, o);
  BusyRun r;
  for (int k = 0; k < steps; ++k) {
    test::run(w, 1);
    r.states.push_back(w.state());
    r.builds += w.profile().contact_list_builds;
    r.spread += w.profile().contact_list_spread;
    r.contacts += w.profile().contacts;
    r.tool_contacts += w.profile().tool_contacts;
    r.broken += w.profile().springs_broken;
  }
  return r;
}

void expect_same_steps(const BusyRun& ref, const BusyRun& other, const std::string& what) {
  ASSERT_EQ(ref.states.size(), other.states.size());
  for (std::size_t k = 0; k < ref.states.size(); ++k) {
    ASSERT_TRUE(ref.states[k] == other.states[k]) << what << ", step " << k;
  }
}

// Every spread (2, 3, 4, 16 substeps), on one thread and on two, steps to the same bits as the
// build at once on one thread, through breaks, late candidates, tool contacts and contacts; and
// the spread builds did go live.
TEST(ContactList, ASpreadBuildNeverChangesTheResult) {
  constexpr int kSteps = 160;
  const BusyRun ref = run_busy(Integrator::kSymplectic, 1, 1, kSteps);
  EXPECT_EQ(ref.spread, 0u);
  EXPECT_GT(ref.broken, 50u);
  EXPECT_GT(ref.contacts, 50u);
  EXPECT_GT(ref.tool_contacts, 0u);
  for (const int substeps : {2, 3, 4, 16}) {
    for (const int threads : {1, 2}) {
      const std::string what = std::to_string(substeps) + " substeps, " + std::to_string(threads) + " threads";
      const BusyRun r = run_busy(Integrator::kSymplectic, substeps, threads, kSteps);
      expect_same_steps(ref, r, what);
      EXPECT_GT(r.spread, 5u) << what << ": spread builds should have gone live";
    }
  }
}

// Implicit Euler looks at the list once a tick: it always builds at once, whatever the setting.
TEST(ContactList, ImplicitEulerBuildsAtOnce) {
  const BusyRun ref = run_busy(Integrator::kImplicit, 1, 1, 60);
  const BusyRun r = run_busy(Integrator::kImplicit, 4, 1, 60);
  expect_same_steps(ref, r, "implicit, 4 substeps");
  EXPECT_EQ(r.spread, 0u);
  EXPECT_EQ(r.builds, ref.builds);
}

// A state restored while a spread build runs drops that build (its snapshot is of the state
// before): the world steps on as a fresh one given the same state.
TEST(ContactList, ARestoreDuringASpreadBuildStepsAsAFreshWorld) {
  SceneDesc s = test::busy_scene(Integrator::kSymplectic);
  s.contact.build_substeps = 8;
  World fresh(s);
  test::run(fresh, 30);
  const State early = fresh.state();
  test::run(fresh, 5);
  const State after = fresh.state();
  // Restores after each of 40 ticks of a busy stretch, during which spread builds (8 substeps,
  // 4 ticks each) run most of the time.
  Index spread = 0;
  for (int k = 0; k < 40; ++k) {
    World m(s);
    test::run(m, 60 + k);
    spread += m.profile().contact_list_spread;
    m.set_state(early);
    test::run(m, 5);
    ASSERT_TRUE(m.state() == after) << "restored after tick " << 60 + k;
  }
  EXPECT_GT(spread, 0u) << "some of the restores should have been between two spread builds";
}


// Two bodies in free flight, without gravity, closing on each other from far apart: every mass of
// a body moves alike, so no block's own bounds grow, and at the build their blocks were no
// neighbours. They must still meet, as with a list rebuilt every substep (skin 0).
TEST(ContactList, RigidBodiesClosingFromFarApartStillMeet) {
  SceneDesc s;
  s.gravity_m_per_s2 = Vec3::Zero();
  s.floor.enabled = false;
  for (const double side : {-1.0, 1.0}) {
    BodyDesc b;
    b.name = side < 0 ? "left" : "right";
    b.material.yield_ratio = 1.02;
    b.material.break_ratio = 1.05;
    b.shape = Shape::box_by_masses(4, 4, 4);
    b.position_m = Vec3(side * 0.15, 0.0, 0.0);
    b.velocity_m_per_s = Vec3(-side * 1.0, 0.0, 0.0);
    s.bodies.push_back(b);
  }
  for (const int substeps : {1, 4}) {
    s.contact.build_substeps = substeps;
    s.contact.skin_ratio = 0.75;
    World w(s);
    s.contact.skin_ratio = 0.0;
    World ref(s);
    Index contacts = 0;
    for (int k = 0; k < 200; ++k) {
      w.step();
      ref.step();
      ASSERT_TRUE(w.state() == ref.state()) << substeps << " substeps, step " << k;
      contacts += ref.profile().contacts;
    }
    EXPECT_GT(contacts, 10u) << "the bodies should have met";
  }
}

}  // namespace
}  // namespace kudaku::core
