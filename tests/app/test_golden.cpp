// Pinned golden state hashes (Box2D's test_determinism.c): every shipped scene stepped 300 ticks
// at its shipped settings, on 1, 2 and 3 threads (every scene split, however small), must end in
// exactly the state whose hash is pinned here; and two scenes with the implicit integrator. A
// change of any result is therefore always deliberate: when a change of the physics changes these
// values, update them in the same commit and say why in its message. The hash covers every field
// of core::KUDAKU_STATE_FIELDS (common/state_hash.hpp).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "common/state_hash.hpp"
#include "config/scene_loader.hpp"
#include "core/world.hpp"
#include "friction_scene.hpp"

namespace kudaku {
namespace {

struct Golden {
  const char* scene;        // under config/scenes/
  const char* overrides;    // one --set PATH=VALUE, or ""
  const char* hash;         // after 300 ticks
};

constexpr int kTicks = 300;

const Golden kGolden[] = {
    {"drop.yaml", "", "12c6fb592127a4a7"},
    {"pattern_a.yaml", "", "04676073dda0c1ce"},
    {"pattern_b.yaml", "", "5f0d6192b1562134"},
    {"pattern_c.yaml", "", "94cecbb6cca8e943"},
    {"pattern_d.yaml", "", "3b63d26409c63526"},
    {"poke.yaml", "", "cbd39b86a073d7ba"},
    {"classes/stability.yaml", "", "53cdf60d4244f9ca"},
    {"classes/dent.yaml", "", "56ef7f5571d24afa"},
    {"classes/crack.yaml", "", "6fc6e6ddf859c05f"},
    {"classes/crush.yaml", "", "c15d0374286f12fe"},
    {"classes/disunion.yaml", "", "12c6fb592127a4a7"},
    {"classes/smash.yaml", "", "26b0d1274ad8e4ee"},
    {"drop.yaml", "solver.integrator=implicit", "ce14026e96970d0a"},
    {"pattern_d.yaml", "solver.integrator=implicit", "683785815acb568b"},
};

class GoldenHash : public ::testing::TestWithParam<int> {};

TEST_P(GoldenHash, EveryShippedSceneEndsInItsPinnedState) {
  const int threads = GetParam();
  for (const Golden& g : kGolden) {
    std::vector<std::string> set;
    if (*g.overrides) set.emplace_back(g.overrides);
    const core::SceneDesc scene =
        config::load_scene_file(std::string(KUDAKU_SOURCE_DIR) + "/config/scenes/" + g.scene, set);
    core::WorldOptions options;
    options.threads = threads;
    options.parallel_min_masses = 0;
    core::World w(scene, options);
    for (int k = 0; k < kTicks; ++k) w.step();
    EXPECT_EQ(hash_hex(state_hash(w.state())), g.hash) << g.scene << " " << g.overrides << ", " << threads << " threads";
  }
}

// The tool's surface contact without friction (friction 0, the default) ends in the state it did
// before friction existed: the rig of tests/core/test_friction.cpp pressed and slid 1 cm, its
// hash pinned from the build before (no shipped scene used the surface contact then), and pinned
// again when the capsule came to be carried by the rigid fit of the tool's handle masses (its
// pose sensed where the reaction acts: docs/model.md, "Tool contact against surfaces").
TEST_P(GoldenHash, TheFrictionlessSurfaceContactIsAsBeforeFriction) {
  core::WorldOptions options;
  options.threads = GetParam();
  options.parallel_min_masses = 0;
  core::World w(test::FrictionRig::scene(0.0, 0.0), options);
  ASSERT_TRUE(w.model().tools[0].surface);
  for (int k = 0; k < 800; ++k) {
    w.set_tool_target(0, test::FrictionRig::target(k, 0.004, 0.01, 0.01), core::Quat::Identity());
    w.step();
  }
  EXPECT_EQ(hash_hex(state_hash(w.state())), "d98e69630704a763") << GetParam() << " threads";
}

INSTANTIATE_TEST_SUITE_P(Threads, GoldenHash, ::testing::Values(1, 2, 3));

}  // namespace
}  // namespace kudaku
