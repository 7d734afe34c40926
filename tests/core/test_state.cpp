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
                        "tool_previous_position_m", "tool_target_orientation", "tool_previous_orientation"}) {
    EXPECT_TRUE(names.count(n)) << n;
  }
}

// Changing any one value of any listed field is seen, and named, by first_difference and ==.
TEST(State, EqualitySeesEveryField) {
  World w(busy_scene(Integrator::kImplicit));
  run(w, 30);
  const State base = w.state();
  EXPECT_TRUE(base == w.state());
  EXPECT_TRUE(first_difference(base, w.state()).empty());
  std::size_t checked = 0;
  for (std::size_t k = 0; k < state_field_count(); ++k) {
    State changed = base;
    std::size_t i = 0;
    std::string name;
    for_each_state_field(changed, [&](const StateField& f, auto& v) {
      if (i++ != k) return;
      name = f.name;
      const auto bytes = state_field_bytes_mut(v);
      ASSERT_FALSE(bytes.empty()) << f.name;
      bytes[bytes.size() / 2] ^= std::byte{0x01};
    });
    EXPECT_FALSE(changed == base) << name;
    EXPECT_EQ(first_difference(base, changed), name);
    ++checked;
  }
  EXPECT_EQ(checked, state_field_count());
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
