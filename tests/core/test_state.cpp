// The State field list (core/state.hpp): equality and first_difference see every listed field,
// set_state checks every field's size, and a restored state steps on to the same bits as the world
// it was saved from (so the list holds everything that influences the next step), for both
// integrators, with drives, tools, breaks and contacts.
#include "core/state.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <set>
#include <stdexcept>
#include <string>

#include "busy_scene.hpp"
#include "friction_scene.hpp"
#include "core/world.hpp"

namespace kudaku::core {
namespace {

using test::busy_scene;
using test::run;

TEST(State, TheListNamesEveryFieldOnce) {
  std::set<std::string> names;
  State s;
  for_each_state_field(s, [&](const StateField& f, auto&) { names.insert(std::string(f.name)); });
  EXPECT_EQ(names.size(), state_field_count());
  for (const char* n : {"tick", "position_m", "velocity_m_per_s", "spring_yield_ratio", "spring_plastic_m",
                        "spring_connected", "spring_loading", "solver_warm_start", "tool_target_position_m",
                        "tool_previous_position_m", "tool_target_orientation", "tool_previous_orientation",
                        "friction_face", "friction_body_point", "friction_tool_point", "friction_static_share"}) {
    EXPECT_TRUE(names.count(n)) << n;
  }
}

// Changing any one value of any listed field is seen, and named, by first_difference and ==.
// The busy scene has no friction, so its friction anchors are empty: those fields are checked in
// the friction rig's state, mid-slide.
TEST(State, EqualitySeesEveryField) {
  World w(busy_scene(Integrator::kImplicit));
  run(w, 30);
  World f(test::FrictionRig::scene(0.6, 0.4));
  for (int k = 0; k < 700; ++k) {
    f.set_tool_target(0, test::FrictionRig::target(k, 0.004, 0.01, 0.01), Quat::Identity());
    f.step();
  }
  std::size_t checked = 0;
  for (const State& base : {w.state(), f.state()}) {
    EXPECT_TRUE(base == base);
    EXPECT_TRUE(first_difference(base, base).empty());
    for (std::size_t k = 0; k < state_field_count(); ++k) {
      State changed = base;
      std::size_t i = 0;
      std::string name;
      bool empty = false;
      for_each_state_field(changed, [&](const StateField& fd, auto& v) {
        if (i++ != k) return;
        name = fd.name;
        const auto bytes = state_field_bytes_mut(v);
        empty = bytes.empty();
        if (!empty) bytes[bytes.size() / 2] ^= std::byte{0x01};
      });
      if (empty) continue;
      EXPECT_FALSE(changed == base) << name;
      EXPECT_EQ(first_difference(base, changed), name);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 2 * state_field_count() - 4);  // all of the rig's, all but the anchors of the busy scene's
}

TEST(State, SetStateNamesTheFieldThatDoesNotFit) {
  World w(busy_scene(Integrator::kSymplectic));
  State s = w.state();
  s.spring_plastic_m.pop_back();
  try {
    w.set_state(s);
    FAIL() << "a state of the wrong size was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("spring_plastic_m"), std::string::npos) << e.what();
  }
  s = w.state();
  s.tool_previous_orientation.push_back(Quat::Identity());
  EXPECT_THROW(w.set_state(s), std::invalid_argument);
}

class Restore : public ::testing::TestWithParam<Integrator> {};

// Saving the state at tick 60 and restoring it into a fresh world gives, 120 ticks on, the same
// bits as the world that never stopped: nothing that influences a step lives outside the list
// (the contact list is rebuilt, fragments are recounted, the drives follow the tick).
TEST_P(Restore, ARestoredStateStepsOnToTheSameBits) {
  const SceneDesc scene = busy_scene(GetParam());
  World a(scene);
  run(a, 60);
  const State saved = a.state();
  run(a, 120);
  World b(scene);
  b.set_state(saved);
  run(b, 120);
  EXPECT_TRUE(a.state() == b.state()) << first_difference(a.state(), b.state());
  EXPECT_EQ(std::memcmp(a.tool_wrench(0).force_n.data(), b.tool_wrench(0).force_n.data(), sizeof(Vec3)), 0);
  // The run exercised what it should.
  Index broken = 0;
  for (std::uint8_t c : a.state().spring_connected) broken += c == 0;
  EXPECT_GT(broken, 0u);
}

INSTANTIATE_TEST_SUITE_P(Integrators, Restore,
                         ::testing::Values(Integrator::kSymplectic, Integrator::kImplicit),
                         [](const auto& info) { return std::string(integrator_name(info.param)); });

}  // namespace
}  // namespace kudaku::core
