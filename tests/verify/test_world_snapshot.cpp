// The WorldSnapshot codec (server/app/world_snapshot.hpp): a state encoded, serialised as a DDS
// writer would (XCDR1), decoded and restored into a fresh world is bit-identical (the same hash,
// and both worlds step on to the same bits), for both integrators; every field of the core's
// state list travels under its own name; and damaged or hostile snapshots are refused with a
// message that names the field, the element and the value.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <string>

#include "app/world_snapshot.hpp"
#include "busy_scene.hpp"
#include "cdr_encode.hpp"
#include "common/state_hash.hpp"
#include "core/world.hpp"
#include "dds/cdr.hpp"
#include "friction_scene.hpp"

namespace {

using namespace kudaku;
using core::Integrator;

server::SnapshotScene scene_info() {
  server::SnapshotScene s;
  s.path = "busy.yaml";
  s.yaml = "bodies: {}  # the scene's text as the server read it\n";
  s.overrides = {"bodies.tool.tool.stiffness=300"};
  s.dt = 1e-3;
  s.server_version = "test";
  return s;
}

// The bytes a recorder stores for a snapshot of `state`.
std::vector<std::uint8_t> snapshot_bytes(const core::State& state) {
  dds::Sample<kudaku_WorldSnapshot> s;
  server::encode_snapshot(state, 7, kudaku_SNAPSHOT_REQUESTED, scene_info(), s);
  return test::encode_sample(*s);
}

class SnapshotRestore : public ::testing::TestWithParam<Integrator> {};

TEST_P(SnapshotRestore, ARestoredWorldHasTheHashAndStepsOnToTheSameBits) {
  const core::SceneDesc scene = test::busy_scene(GetParam());
  core::World a(scene);
  test::run(a, 60);  // breaks, yields, contacts and the tool under way
  const std::vector<std::uint8_t> bytes = snapshot_bytes(a.state());
  const server::WorldSnapshotData d = server::decode_snapshot_cdr(bytes);
  EXPECT_EQ(d.tick, 60u);
  EXPECT_EQ(d.generation, 7u);
  EXPECT_EQ(d.reason, kudaku_SNAPSHOT_REQUESTED);
  EXPECT_EQ(d.scene.yaml, scene_info().yaml);
  EXPECT_EQ(d.scene.overrides, scene_info().overrides);
  EXPECT_EQ(d.state_hash, state_hash(a.state()));
  EXPECT_TRUE(d.state == a.state()) << core::first_difference(d.state, a.state());

  core::World b(scene);
  b.set_state(d.state);
  ASSERT_EQ(state_hash(b.state()), state_hash(a.state()));
  for (int k = 0; k < 120; ++k) {
    test::run(a, 1);
    test::run(b, 1);
    ASSERT_EQ(state_hash(b.state()), state_hash(a.state())) << "tick " << a.state().tick;
  }
  EXPECT_TRUE(a.state() == b.state()) << core::first_difference(a.state(), b.state());
  core::Index broken = 0;
  for (std::uint8_t c : a.state().spring_connected) broken += c == 0;
  EXPECT_GT(broken, 0u) << "the run should break springs";
}

INSTANTIATE_TEST_SUITE_P(BothIntegrators, SnapshotRestore,
                         ::testing::Values(Integrator::kSymplectic, Integrator::kImplicit));

// The friction's stick anchors (docs/model.md, "Friction") are state: a snapshot taken mid-slide
// carries them (extent "per friction anchor"), and the restored world slides on to the same bits.
TEST(WorldSnapshot, CarriesTheFrictionAnchors) {
  const core::SceneDesc scene = test::FrictionRig::scene(0.6, 0.4);
  auto drive = [](core::World& w, int from, int ticks) {
    for (int k = from; k < from + ticks; ++k) {
      w.set_tool_target(0, test::FrictionRig::target(k, 0.004, 0.01, 0.01), core::Quat::Identity());
      w.step();
    }
  };
  core::World a(scene);
  drive(a, 0, 700);
  ASSERT_NE(a.state().friction_face[0], core::kNoAnchor);
  const server::WorldSnapshotData d = server::decode_snapshot_cdr(snapshot_bytes(a.state()));
  EXPECT_TRUE(d.state == a.state()) << core::first_difference(d.state, a.state());
  core::World b(scene);
  b.set_state(d.state);
  drive(a, 700, 300);
  drive(b, 700, 300);
  EXPECT_TRUE(a.state() == b.state()) << core::first_difference(a.state(), b.state());
  const core::Model& m = a.model();
  dds::Sample<kudaku_WorldSnapshot> s;
  server::encode_snapshot(a.state(), 0, kudaku_SNAPSHOT_PERIODIC, scene_info(), s);
  std::uint64_t values = 0;
  for (std::uint32_t k = 0; k < s->fields._length; ++k) {
    const kudaku_StateFieldValues& f = s->fields._buffer[k];
    values += f.u64._length * 8ull + f.f64._length * 8ull + f.u8._length;
  }
  EXPECT_EQ(server::snapshot_state_bytes(m.mass_count(), m.spring_count(), m.tools.size(),
                                         m.friction_anchor_count()),
            values);
  EXPECT_EQ(m.friction_anchor_count(), 2u);  // one tool, two bodies (the tool's own is never touched)
}

TEST(WorldSnapshot, CarriesEveryFieldOfTheStateListByName) {
  core::World w(test::busy_scene(Integrator::kImplicit));
  test::run(w, 5);
  dds::Sample<kudaku_WorldSnapshot> s;
  server::encode_snapshot(w.state(), 0, kudaku_SNAPSHOT_PERIODIC, scene_info(), s);
  ASSERT_EQ(s->fields._length, core::state_field_count());
  std::uint32_t i = 0;
  core::for_each_state_field(w.state(), [&](const core::StateField& f, const auto&) {
    EXPECT_EQ(std::string(s->fields._buffer[i].name), std::string(f.name));
    ++i;
  });
  // Exact doubles: the position of mass 3 is the state's, bit for bit.
  const kudaku_StateFieldValues& pos = s->fields._buffer[1];
  ASSERT_EQ(std::string(pos.name), "position_m");
  ASSERT_EQ(pos.kind, kudaku_STATE_VALUE_VEC3);
  EXPECT_EQ(std::memcmp(&pos.f64._buffer[9], w.state().position_m[3].data(), 3 * sizeof(double)), 0);
  // Quaternions travel w x y z, as everywhere in the protocol.
  const core::Quat q = w.state().tool_target_orientation[0];
  const kudaku_StateFieldValues& ori = s->fields._buffer[10];
  ASSERT_EQ(std::string(ori.name), "tool_target_orientation");
  EXPECT_EQ(ori.f64._buffer[0], q.w());
  EXPECT_EQ(ori.f64._buffer[3], q.z());
  // The size estimate the docs give is the state's values.
  const core::Model& m = w.model();
  std::uint64_t values = 0;
  for (std::uint32_t k = 0; k < s->fields._length; ++k) {
    const kudaku_StateFieldValues& f = s->fields._buffer[k];
    values += f.u64._length * 8ull + f.f64._length * 8ull + f.u8._length;
  }
  EXPECT_EQ(server::snapshot_state_bytes(m.mass_count(), m.spring_count(), m.tools.size()), values);
}

// A snapshot changed by `alter` must be refused with a message holding every one of `expect`.
// The values are checked before the hash, so a forged hash does not let a hostile value in.
void expect_refused(const std::function<void(kudaku_WorldSnapshot&)>& alter,
                    std::initializer_list<const char*> expect) {
  core::World w(test::busy_scene(Integrator::kSymplectic));
  test::run(w, 10);
  dds::Sample<kudaku_WorldSnapshot> s;
  server::encode_snapshot(w.state(), 0, kudaku_SNAPSHOT_PERIODIC, scene_info(), s);
  alter(*s);
  const std::vector<std::uint8_t> bytes = test::encode_sample(*s);
  try {
    (void)server::decode_snapshot_cdr(bytes);
    FAIL() << "a damaged snapshot was accepted";
  } catch (const server::SnapshotError& e) {
    for (const char* x : expect)
      EXPECT_NE(std::string(e.what()).find(x), std::string::npos) << "'" << x << "' in: " << e.what();
  }
}

kudaku_StateFieldValues& field(kudaku_WorldSnapshot& s, const char* name) {
  for (std::uint32_t i = 0; i < s.fields._length; ++i)
    if (std::string(s.fields._buffer[i].name) == name) return s.fields._buffer[i];
  throw std::runtime_error(std::string("no field ") + name);
}

TEST(WorldSnapshot, AChangedValueIsRefusedAsDamaged) {
  expect_refused([](kudaku_WorldSnapshot& s) { field(s, "position_m").f64._buffer[4] += 1e-12; }, {"WorldSnapshot of tick 10", "damaged", "hash"});
  expect_refused([](kudaku_WorldSnapshot& s) { s.state_hash ^= 1; }, {"damaged"});
}

TEST(WorldSnapshot, HostileValuesAreRefusedNamingFieldElementAndValue) {
  expect_refused([](kudaku_WorldSnapshot& s) {
    field(s, "velocity_m_per_s").f64._buffer[7] = std::numeric_limits<double>::quiet_NaN();
  }, {"velocity_m_per_s", "element 2", "nan", "not finite"});
  expect_refused([](kudaku_WorldSnapshot& s) { field(s, "spring_connected").u8._buffer[5] = 7; }, {"spring_connected", "element 5", "value 7", "0 or 1"});
  expect_refused([](kudaku_WorldSnapshot& s) { field(s, "spring_plastic_m").count += 1; },
                 {"spring_plastic_m", "count"});
  // A count far beyond the message's values is refused before anything is sized by it.
  expect_refused([](kudaku_WorldSnapshot& s) { field(s, "position_m").count = 0xffffffffu; },
                 {"position_m", "count 4294967295", "needs"});
  expect_refused([](kudaku_WorldSnapshot& s) { field(s, "position_m").f64._length -= 3; },
                 {"position_m", "count", "f64"});
  expect_refused([](kudaku_WorldSnapshot& s) { field(s, "spring_loading").kind = kudaku_STATE_VALUE_F64; }, {"spring_loading", "kind 1", "double"});
  expect_refused([](kudaku_WorldSnapshot& s) { field(s, "tool_target_position_m").extent = kudaku_STATE_EXTENT_MASSES; }, {"tool_target_position_m", "extent 1", "per mass"});
  expect_refused([](kudaku_WorldSnapshot& s) {
    std::snprintf(field(s, "spring_yield_ratio").name, 64, "%s", "spring_yield");
  }, {"field 3", "'spring_yield'", "'spring_yield_ratio'"});
  expect_refused([](kudaku_WorldSnapshot& s) { s.fields._length -= 1; },
                 {"15 state fields", "16"});
  expect_refused([](kudaku_WorldSnapshot& s) { s.tick += 1; }, {"tick field says 10"});
  expect_refused([](kudaku_WorldSnapshot& s) { s.dt = -1; }, {"dt = -1"});
}

TEST(WorldSnapshot, BytesThatAreNotASnapshotAreRefused) {
  std::vector<std::uint8_t> bytes = snapshot_bytes(core::World(test::busy_scene(Integrator::kSymplectic)).state());
  bytes.resize(bytes.size() / 2);
  EXPECT_THROW((void)server::decode_snapshot_cdr(bytes), server::SnapshotError);
}

// A snapshot that decodes but does not fit the scene it is restored into: set_state names the
// field (the tools' caller adds the file).
TEST(WorldSnapshot, ASnapshotOfAnotherSceneDoesNotRestore) {
  core::World a(test::busy_scene(Integrator::kSymplectic));
  core::SceneDesc other = test::busy_scene(Integrator::kSymplectic);
  other.bodies.pop_back();  // no tool
  core::World b(other);
  const server::WorldSnapshotData d = server::decode_snapshot_cdr(snapshot_bytes(a.state()));
  try {
    b.set_state(d.state);
    FAIL() << "a snapshot of another scene was restored";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("state field"), std::string::npos) << e.what();
  }
}

}  // namespace
