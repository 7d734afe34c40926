#include "core/world.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <algorithm>
#include <cstdlib>
#include <new>

#include "count_new.hpp"  // step() must not allocate: g_allocations, g_counting

using kudaku::test::g_allocations;
using kudaku::test::g_counting;

namespace kudaku::core {
namespace {

BodyDesc ball(const std::string& name, double yp, double bp, const Vec3& pos, const Vec3& vel) {
  BodyDesc b;
  b.name = name;
  b.material.yield_ratio = yp;
  b.material.break_ratio = bp;
  b.shape = Shape::sphere(0.04);
  b.position_m = pos;
  b.velocity_m_per_s = vel;
  return b;
}

// Most tests run for both integrators (the Integrator parameter of the fixture below).
Integrator g_integrator = Integrator::kSymplectic;

SceneDesc scene() {
  SceneDesc s;
  s.solver.integrator = g_integrator;
  return s;
}

SceneDesc free_flight() {
  SceneDesc s = scene();
  s.floor.enabled = false;
  s.contact.enabled = false;
  return s;
}

class WorldTest : public ::testing::TestWithParam<Integrator> {
 protected:
  void SetUp() override { g_integrator = GetParam(); }
  void TearDown() override { g_integrator = Integrator::kSymplectic; }
};

}  // namespace
void PrintTo(Integrator i, std::ostream* os) { *os << integrator_name(i); }
namespace {

std::string integrator_label(const ::testing::TestParamInfo<Integrator>& info) {
  return std::string(integrator_name(info.param));
}

double relative_momentum_error(const Vec3& p0, const Vec3& p1, double scale) {
  return (p1 - p0).norm() / scale;
}

// A spinning, translating body whose masses also carry a deterministic pseudo-random velocity
// field, so that springs stretch, compress, yield and break.
World spinning_world(double yp, double bp) {
  SceneDesc s = free_flight();
  BodyDesc b = ball("spinner", yp, bp, Vec3(0.1, -0.2, 0.3), Vec3(0.3, -0.1, 0.2));
  b.angular_velocity_rad_per_s = Vec3(5.0, -12.0, 30.0);
  s.bodies.push_back(b);
  World w(s);
  State st = w.state();
  std::uint32_t seed = 12345;
  for (Vec3& v : st.velocity_m_per_s) {
    for (int k = 0; k < 3; ++k) {
      seed = seed * 1664525u + 1013904223u;
      v[k] += 0.4 * (static_cast<double>(seed >> 8) / 16777216.0 - 0.5);
    }
  }
  w.set_state(st);
  return w;
}

double total_mass(const World& w) {
  double m = 0;
  for (double mi : w.model().mass_kg) m += mi;
  return m;
}

TEST_P(WorldTest, FreeFlightConservesLinearMomentumElastic) {
  World w = spinning_world(1.5, 2.0);
  const Vec3 p0 = w.linear_momentum();
  const double scale = total_mass(w) * 1.0;  // momentum of the body at 1 m/s
  for (int k = 0; k < 2000; ++k) w.step();
  EXPECT_LT(relative_momentum_error(p0, w.linear_momentum(), scale), 1e-9);
  EXPECT_LT(relative_momentum_error(p0, w.linear_momentum(), p0.norm()), 1e-9);
}

TEST_P(WorldTest, FreeFlightConservesLinearMomentumWhileYieldingAndBreaking) {
  World w = spinning_world(1.01, 1.03);
  const Vec3 p0 = w.linear_momentum();
  int broken = 0, yielded = 0;
  for (int k = 0; k < 2000; ++k) {
    w.step();
    broken += static_cast<int>(w.profile().springs_broken);
    yielded += static_cast<int>(w.profile().springs_yielded);
  }
  ASSERT_GT(broken, 0);
  ASSERT_GT(yielded, 0);
  EXPECT_LT(relative_momentum_error(p0, w.linear_momentum(), p0.norm()), 1e-9);
}

// Implicit Euler dissipates: the mechanical energy never rises. Symplectic Euler keeps a nearby
// energy and so oscillates about it by O((h w)^2) while the dashpots and the plastic work take it
// down: it never exceeds the start by more than that, and it falls over the run.
TEST_P(WorldTest, MechanicalEnergyNeverRisesInFreeFlight) {
  for (const auto& [yp, bp] : {std::pair{1.5, 2.0}, std::pair{1.01, 1.03}}) {
    World w = spinning_world(yp, bp);
    const double e0 = w.kinetic_energy_j() + w.elastic_energy_j();
    double e_prev = e0, e_max = e0;
    for (int k = 0; k < 2000; ++k) {
      w.step();
      const double e = w.kinetic_energy_j() + w.elastic_energy_j();
      if (GetParam() == Integrator::kImplicit) {
        ASSERT_LE(e, e_prev * (1.0 + 1e-12)) << "step " << k << " yp " << yp;
      }
      e_max = std::max(e_max, e);
      e_prev = e;
    }
    EXPECT_LE(e_max, e0 * 1.01) << "yp " << yp;
    EXPECT_LT(e_prev, e0) << "yp " << yp;
  }
}

TEST_P(WorldTest, StepDoesNotAllocate) {
  SceneDesc s = scene();
  s.bodies.push_back(ball("a", 1.01, 1.02, Vec3(0, 0, 0.05), Vec3(0, 0, -0.6)));
  s.bodies.push_back(ball("b", 1.01, 1.05, Vec3(0.2, 0, 0.05), Vec3(-0.5, 0, -0.3)));
  World w(s);
  g_allocations = 0;
  g_counting = true;
  Index broken = 0, spread = 0;
  for (int k = 0; k < 300; ++k) {
    w.step();
    broken += w.profile().springs_broken;
    spread += w.profile().contact_list_spread;
  }
  g_counting = false;
  ASSERT_GT(broken, 0u);  // the run exercised breaking and fragment updates
  // ... and, with symplectic Euler, contact lists built over substeps beside the live one.
  if (GetParam() == Integrator::kSymplectic) ASSERT_GT(spread, 0u);
  EXPECT_EQ(g_allocations.load(), 0);
}

TEST_P(WorldTest, SameSceneGivesBitIdenticalStates) {
  SceneDesc s = scene();
  s.bodies.push_back(ball("a", 1.01, 1.05, Vec3(0, 0, 0.045), Vec3(0, 0, -0.6)));
  World w1(s), w2(s);
  for (int k = 0; k < 400; ++k) {
    w1.step();
    w2.step();
  }
  const State& a = w1.state();
  const State& b = w2.state();
  ASSERT_EQ(a.position_m.size(), b.position_m.size());
  for (std::size_t i = 0; i < a.position_m.size(); ++i) {
    ASSERT_EQ(a.position_m[i], b.position_m[i]);
    ASSERT_EQ(a.velocity_m_per_s[i], b.velocity_m_per_s[i]);
  }
  EXPECT_EQ(a.spring_connected, b.spring_connected);
  EXPECT_EQ(a.spring_yield_ratio, b.spring_yield_ratio);
  EXPECT_EQ(a.spring_plastic_m, b.spring_plastic_m);
}

TEST_P(WorldTest, FloorBouncesABodyBackUp) {
  SceneDesc s = scene();
  s.contact.enabled = false;
  s.bodies.push_back(ball("a", 1.5, 2.0, Vec3(0, 0, 0.045), Vec3(0, 0, -0.6)));
  World w(s);
  for (int k = 0; k < 300; ++k) w.step();
  EXPECT_GT(w.linear_momentum().z(), 0.0);
  for (const Vec3& p : w.state().position_m) EXPECT_GE(p.z(), 0.0);
  EXPECT_EQ(w.body_stats(0).outcome, Outcome::kStability);
}

// Two-mass dumbbells (a 2 x 1 x 1 box) placed by hand.
SceneDesc dumbbells(int count) {
  SceneDesc s = scene();
  s.floor.enabled = false;
  for (int i = 0; i < count; ++i) {
    BodyDesc b;
    b.name = "d" + std::to_string(i);
    b.shape = Shape::box_by_masses(2, 1, 1);
    b.position_m = Vec3(0.0, 0.1 * i, 0.0);
    s.bodies.push_back(b);
  }
  return s;
}

TEST_P(WorldTest, ContactTakesTheClosestPairAndEachMassOnce) {
  SceneDesc s = dumbbells(3);
  s.solver.substeps = 1;  // a dumbbell is stable at one substep: contacts once per step
  World w(s);
  ASSERT_EQ(w.model().mass_count(), 6u);
  const double L = 0.01, dc = w.model().contact_distance_m;
  ASSERT_NEAR(dc, L * std::sqrt(3.0) / 3.0, 1e-15);
  State st = w.state();
  // Dumbbells along x: masses (0,1), (2,3), (4,5). Put mass 1 of the first at the origin, the
  // second's mass 2 at 0.4 L on +y and the third's mass 4 at 0.5 L on -y: both touch mass 1, the
  // second is closer; masses 2 and 4 are 0.9 L apart, beyond d_c.
  auto place = [&](Index first, const Vec3& p) {
    st.position_m[first] = p;
    st.position_m[first + 1] = p + Vec3(L, 0, 0);
  };
  place(0, Vec3(-L, 0, 0));
  place(2, Vec3(0, 0.4 * L, 0));
  place(4, Vec3(0, -0.5 * L, 0));
  for (Vec3& v : st.velocity_m_per_s) v.setZero();
  w.set_state(st);
  w.step();
  EXPECT_EQ(w.profile().contact_pairs, 2u);
  EXPECT_EQ(w.profile().contacts, 1u);
  const auto& x = w.state().position_m;
  EXPECT_NEAR((x[2] - x[1]).norm(), dc, 1e-12);      // pushed back to d_c
  EXPECT_EQ(x[4], Vec3(0, -0.5 * L, 0));             // not touched this step
}

TEST_P(WorldTest, ContactExchangesTheNormalVelocity) {
  SceneDesc s = dumbbells(2);
  World w(s);
  State st = w.state();
  const double L = 0.01;
  // Head-on along y: the two dumbbells approach each other at 0.2 m/s.
  st.position_m = {Vec3(0, 0, 0), Vec3(L, 0, 0), Vec3(0, 0.55 * L, 0), Vec3(L, 0.55 * L, 0)};
  st.velocity_m_per_s = {Vec3(0, 0.1, 0), Vec3(0, 0.1, 0), Vec3(0, -0.1, 0), Vec3(0, -0.1, 0)};
  w.set_state(st);
  const Vec3 p0 = w.linear_momentum();
  w.step();
  EXPECT_EQ(w.profile().contacts, 2u);
  const auto& v = w.state().velocity_m_per_s;
  EXPECT_NEAR(v[0].y(), -0.1, 1e-9);
  EXPECT_NEAR(v[2].y(), 0.1, 1e-9);
  EXPECT_LT((w.linear_momentum() - p0).norm(), 1e-18);
}

TEST_P(WorldTest, DebrisTakesNoContact) {
  SceneDesc s = scene();
  s.floor.enabled = false;
  for (int i = 0; i < 2; ++i) {
    BodyDesc b;
    b.name = "m" + std::to_string(i);
    b.shape = Shape::box_by_masses(1, 1, 1);  // one mass, no spring: debris from the start
    b.position_m = Vec3(0.0, i ? 0.003 : 0.0, 0.0);
    b.velocity_m_per_s = Vec3(0.0, i ? -0.5 : 0.5, 0.0);
    s.bodies.push_back(b);
  }
  World w(s);
  w.step();
  EXPECT_EQ(w.profile().contact_candidates, 0u);
  EXPECT_EQ(w.profile().contacts, 0u);
  EXPECT_DOUBLE_EQ(w.state().velocity_m_per_s[0].y(), 0.5);
}

TEST_P(WorldTest, FragmentsFollowBreaks) {
  SceneDesc s = free_flight();
  BodyDesc b;
  b.name = "bar";
  b.material.yield_ratio = 1.01;
  b.material.break_ratio = 1.02;
  b.shape = Shape::box_by_masses(8, 3, 3);
  s.bodies.push_back(b);
  World w(s);
  EXPECT_EQ(w.body_stats(0).fragments, 1u);
  // Pull the two halves apart fast.
  State st = w.state();
  for (std::size_t i = 0; i < st.position_m.size(); ++i) {
    st.velocity_m_per_s[i] = Vec3(st.position_m[i].x() < 0 ? -2.0 : 2.0, 0, 0);
  }
  w.set_state(st);
  for (int k = 0; k < 50; ++k) w.step();
  const BodyStats bs = w.body_stats(0);
  EXPECT_GE(bs.fragments, 2u);
  EXPECT_GT(bs.broken, 0u);
  EXPECT_LT(bs.largest_fragment_share, 1.0);
  // Labels: masses joined by a connected spring share a fragment label, and the largest fragment
  // size matches the labels.
  const auto labels = w.fragment_of_mass();
  for (Index sidx = 0; sidx < w.model().spring_count(); ++sidx) {
    if (w.state().spring_connected[sidx]) {
      EXPECT_EQ(labels[w.model().spring_a[sidx]], labels[w.model().spring_b[sidx]]);
    }
  }
  std::vector<Index> size(w.model().mass_count(), 0);
  for (Index l : labels) ++size[l];
  EXPECT_EQ(*std::max_element(size.begin(), size.end()), bs.largest_fragment);
}

TEST_P(WorldTest, DriveHoldsTheHandleAtConstantVelocity) {
  SceneDesc s = scene();
  s.floor.enabled = false;
  BodyDesc pusher = ball("pusher", 1.01, 1.03, Vec3(0, 0, 0), Vec3::Zero());
  pusher.shape = Shape::sphere(0.02);
  pusher.drive_handle_fraction = 0.5;
  pusher.drive_velocity_m_per_s = Vec3(0.5, 0, 0);
  s.bodies.push_back(pusher);
  s.bodies.push_back(ball("target", 1.01, 1.03, Vec3(0.075, 0, 0), Vec3::Zero()));
  World w(s);
  const Index n0 = w.model().bodies[0].mass_count;
  std::vector<Vec3> x0(w.state().position_m.begin(), w.state().position_m.begin() + n0);
  Index driven = 0;
  for (Index i = 0; i < n0; ++i) {
    if (w.held_by_drive(i)) {
      ++driven;
      EXPECT_LE(x0[i].x(), 1e-12);  // the handle is the back half along +x
    }
  }
  EXPECT_EQ(driven, (n0 + 1) / 2);
  Index contacts = 0;
  for (int k = 0; k < 100; ++k) {
    w.step();
    contacts += w.profile().contacts;
  }
  ASSERT_GT(contacts, 0u);
  for (Index i = 0; i < n0; ++i) {
    if (!w.held_by_drive(i)) continue;
    EXPECT_NEAR(w.state().position_m[i].x(), x0[i].x() + 0.05, 1e-12);
    EXPECT_EQ(w.state().velocity_m_per_s[i], Vec3(0.5, 0, 0));
  }
  // The target was pushed along +x.
  Vec3 p = Vec3::Zero();
  for (Index i = n0; i < w.model().mass_count(); ++i) p += w.state().velocity_m_per_s[i];
  EXPECT_GT(p.x(), 0.0);
}

TEST_P(WorldTest, DriveLetsGoAfterItsDuration) {
  SceneDesc s = scene();
  s.floor.enabled = false;
  s.contact.enabled = false;
  BodyDesc b = ball("pusher", 1.5, 2.0, Vec3::Zero(), Vec3(0.5, 0, 0));
  b.drive_handle_fraction = 0.5;
  b.drive_velocity_m_per_s = Vec3(0.5, 0, 0);
  b.drive_duration_s = 0.01;
  s.bodies.push_back(b);
  World w(s);
  Index held = 0;
  for (Index i = 0; i < w.model().mass_count(); ++i) held += w.held_by_drive(i);
  EXPECT_GT(held, 0u);
  for (int k = 0; k < 10; ++k) w.step();
  for (Index i = 0; i < w.model().mass_count(); ++i) EXPECT_FALSE(w.held_by_drive(i));
}

TEST_P(WorldTest, AnEmptySceneSteps) {
  World w{scene()};
  for (int k = 0; k < 3; ++k) w.step();
  EXPECT_EQ(w.state().tick, 3u);
  EXPECT_TRUE(w.all_finite());
  EXPECT_EQ(w.kinetic_energy_j(), 0.0);
}

TEST_P(WorldTest, SpringCountsTrackBreaks) {
  World w = spinning_world(1.01, 1.03);
  for (int k = 0; k < 200; ++k) w.step();
  for (Index i = 0; i < w.model().mass_count(); ++i) {
    int c = 0;
    for (Index e = w.model().adj_offset[i]; e < w.model().adj_offset[i + 1]; ++e) {
      c += w.state().spring_connected[w.model().adj_spring[e]];
    }
    ASSERT_EQ(c, w.spring_count_at(i));
  }
}

// A box cracking on the floor, struck by a ball: floor and mass-mass contacts, breaks that expose
// interior masses (late candidates of the contact list), fragments splitting off.
SceneDesc cracking_scene() {
  SceneDesc s = scene();
  BodyDesc box;
  box.name = "box";
  box.material.yield_ratio = 1.02;
  box.material.break_ratio = 1.05;
  box.shape = Shape::box_by_masses(7, 6, 6);
  box.position_m = Vec3(0.0, 0.0, 0.0235);
  box.velocity_m_per_s = Vec3(0.0, 0.0, -1.0);
  s.bodies.push_back(box);
  BodyDesc striker = ball("striker", 1.02, 1.06, Vec3(0.013, 0.021, 0.09), Vec3(0, 0, -1.5));
  striker.shape = Shape::sphere(0.02);
  s.bodies.push_back(striker);
  return s;
}

// The contact list is a cache: its skin changes when it is rebuilt, never a result (as long as the
// list has room: overflow is the documented exception). A skin of 0 rebuilds it for every
// substep; 1.2 L holds pairs almost two lattice spacings apart.
TEST_P(WorldTest, ContactListSkinNeverChangesTheResult) {
  SceneDesc s = cracking_scene();
  s.contact.max_pairs_per_mass = 24;
  World ref(s);
  s.contact.skin_ratio = 0.0;
  World tight(s);
  s.contact.skin_ratio = 1.2;
  World wide(s);
  Index broken = 0, contacts = 0, builds_ref = 0, builds_tight = 0;
  for (int k = 0; k < 150; ++k) {
    ref.step();
    tight.step();
    wide.step();
    ASSERT_TRUE(ref.state() == tight.state()) << "step " << k << ": " << first_difference(ref.state(), tight.state());
    ASSERT_TRUE(ref.state() == wide.state()) << "step " << k << ": " << first_difference(ref.state(), wide.state());
    broken += ref.profile().springs_broken;
    contacts += ref.profile().contacts;
    builds_ref += ref.profile().contact_list_builds;
    builds_tight += tight.profile().contact_list_builds;
    ASSERT_EQ(wide.profile().contact_overflow, 0u) << "step " << k;
  }
  EXPECT_GT(broken, 100u);
  EXPECT_GT(contacts, 100u);
  EXPECT_LT(builds_ref, builds_tight / 4) << "the skin should save rebuilds";
}

// The contact list's grid covers the box of the surface masses' cells up to a capacity; a body
// far away stretches that box past it, and the cells beyond are clamped onto its edge. The bodies
// that touch step exactly as they do without the far one (which only makes the list dearer).
// Symplectic Euler only: implicit Euler's conjugate gradients sum over every mass, so there a far
// body changes the iterations of all.
TEST(ContactList, AFarBodyChangesNothingForTheOthers) {
  SceneDesc s = cracking_scene();
  World ref(s);
  s.bodies.push_back(ball("far", 1.02, 1.05, Vec3(400.0, -300.0, 250.0), Vec3(2.0, 1.0, -0.5)));
  s.bodies.back().shape = Shape::sphere(0.02);
  World with_far(s);
  const Index n = ref.model().mass_count(), ns = ref.model().spring_count();
  ASSERT_GT(with_far.model().mass_count(), n);
  Index broken = 0, contacts = 0;
  for (int k = 0; k < 150; ++k) {
    ref.step();
    with_far.step();
    const State& a = ref.state();
    const State& b = with_far.state();
    for (Index i = 0; i < n; ++i) {
      ASSERT_TRUE(a.position_m[i] == b.position_m[i] && a.velocity_m_per_s[i] == b.velocity_m_per_s[i])
          << "step " << k << ", mass " << i;
    }
    for (Index q = 0; q < ns; ++q) {
      ASSERT_EQ(a.spring_connected[q], b.spring_connected[q]) << "step " << k << ", spring " << q;
      ASSERT_EQ(a.spring_plastic_m[q], b.spring_plastic_m[q]) << "step " << k << ", spring " << q;
    }
    ASSERT_EQ(with_far.profile().contact_overflow, 0u) << "step " << k;
    broken += ref.profile().springs_broken;
    contacts += ref.profile().contacts;
  }
  EXPECT_GT(broken, 100u);
  EXPECT_GT(contacts, 100u);
}

// Fragments are updated after each step's breaks without a full recount; the labels and counts are
// the ones a full recount (set_state on a fresh world) gives.
TEST_P(WorldTest, FragmentsAfterBreaksMatchAFullRecount) {
  const SceneDesc s = cracking_scene();
  World w(s);
  Index checks = 0;
  for (int k = 0; k < 200; ++k) {
    w.step();
    if (k % 20 != 19) continue;
    World fresh(s);
    fresh.set_state(w.state());
    const auto a = w.fragment_of_mass(), b = fresh.fragment_of_mass();
    ASSERT_TRUE(std::equal(a.begin(), a.end(), b.begin(), b.end())) << "step " << k;
    for (Index body = 0; body < w.model().bodies.size(); ++body) {
      const BodyStats x = w.body_stats(body), y = fresh.body_stats(body);
      EXPECT_EQ(x.fragments, y.fragments);
      EXPECT_EQ(x.largest_fragment, y.largest_fragment);
      EXPECT_EQ(x.debris, y.debris);
    }
    ++checks;
  }
  EXPECT_GT(w.body_stats(0).fragments, 5u) << "the box should have split";
  EXPECT_EQ(checks, 10u);
}

INSTANTIATE_TEST_SUITE_P(Integrators, WorldTest,
                         ::testing::Values(Integrator::kSymplectic, Integrator::kImplicit), integrator_label);

}  // namespace
}  // namespace kudaku::core
