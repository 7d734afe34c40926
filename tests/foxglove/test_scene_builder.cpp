// The derived scene channels (client_examples/foxglove/scene_builder.hpp) from native samples
// serialised as a DDS writer would: what each body's SceneUpdate holds (springs by state, masses,
// metadata), the thinning to a rate of simulated time, the tool's force arrow and frame, a new
// generation clearing the scene, and hostile input (sizes, indices, NaN, malformed CDR) dropped
// and counted instead of passed on.
#include "foxglove/scene_builder.hpp"

#include "cdr_encode.hpp"
#include "dds/kudaku_dds.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>

namespace kudaku::foxglove {
namespace {

using test::encode_sample;

// A body of `n` masses in a row at x = i * 0.01, springs between neighbours.
struct RowBody {
  std::uint32_t id = 1;
  std::uint32_t generation = 1;
  bool is_tool = false;
  std::uint32_t n = 4;
  std::vector<kudaku_SpringPair> springs;
  std::vector<double> rest;
  std::vector<kudaku_Point3f> positions;
  std::vector<std::uint8_t> states;

  RowBody(std::uint32_t id_, std::uint32_t masses, bool tool = false)
      : id(id_), is_tool(tool), n(masses) {
    for (std::uint32_t i = 0; i + 1 < n; ++i) {
      springs.push_back({i, i + 1});
      rest.push_back(0.01);
    }
    for (std::uint32_t i = 0; i < n; ++i)
      positions.push_back({0.01f * static_cast<float>(i), 0.5f, 0.25f * static_cast<float>(id)});
    states.assign(springs.size(), kudaku_SPRING_ELASTIC);
  }

  std::vector<std::uint8_t> topology() {
    kudaku_BodyTopology t{};
    t.body_id = id;
    t.generation = generation;
    char name[] = "block";
    t.name = name;
    t.is_tool = is_tool;
    t.mass_count = n;
    t.spacing = 0.01;
    t.springs._buffer = springs.data();
    t.springs._length = t.springs._maximum = static_cast<std::uint32_t>(springs.size());
    t.rest_lengths._buffer = rest.data();
    t.rest_lengths._length = t.rest_lengths._maximum = static_cast<std::uint32_t>(rest.size());
    return encode_sample(t);
  }

  std::vector<std::uint8_t> state(std::uint64_t tick) {
    kudaku_BodyState s{};
    s.body_id = id;
    s.tick = tick;
    s.generation = generation;
    s.positions._buffer = positions.data();
    s.positions._length = s.positions._maximum = static_cast<std::uint32_t>(positions.size());
    s.spring_state._buffer = states.data();
    s.spring_state._length = s.spring_state._maximum = static_cast<std::uint32_t>(states.size());
    s.fragment_count = 1;
    s.outcome = kudaku_OUTCOME_CRACK;
    return encode_sample(s);
  }
};

constexpr std::int64_t kT0 = 1'765'000'000'000'000'000;

std::vector<DerivedMessage> feed(SceneBuilder& b, std::string_view topic,
                                 const std::vector<std::uint8_t>& cdr, std::int64_t t = kT0,
                                 bool* kept = nullptr) {
  std::vector<DerivedMessage> out;
  const bool k = b.on_sample(topic, cdr, t, out);
  if (kept != nullptr) *kept = k;
  return out;
}

SceneUpdate decode_update(const DerivedMessage& m) {
  SceneUpdate u;
  std::string error;
  EXPECT_TRUE(decode(m.cdr, u, error)) << error;
  return u;
}

TEST(SceneBuilder, StatesDrawTheBodyOfTheirTopology) {
  SceneBuilder b;
  RowBody body(1, 5);
  auto out = feed(b, kudaku_TOPIC_BODY_TOPOLOGY, body.topology());
  EXPECT_TRUE(out.empty()) << "the first scene has nothing before it to clear";
  EXPECT_TRUE(feed(b, kudaku_TOPIC_BODY_STATE, RowBody(3, 2).state(0)).empty())
      << "a body without a topology is not drawn";

  body.states = {kudaku_SPRING_ELASTIC, kudaku_SPRING_YIELDED, kudaku_SPRING_BROKEN,
                 kudaku_SPRING_ELASTIC};
  out = feed(b, kudaku_TOPIC_BODY_STATE, body.state(7), kT0 + 5);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].channel, SceneChannel::kBodies);
  EXPECT_EQ(out[0].time_ns, kT0 + 5);
  const SceneUpdate u = decode_update(out[0]);
  ASSERT_EQ(u.entities.size(), 1u);
  const SceneEntity& e = u.entities[0];
  EXPECT_EQ(e.id, "body_1");
  EXPECT_EQ(e.frame_id, "world");
  EXPECT_EQ(time_to_ns(e.timestamp), kT0 + 5);
  EXPECT_EQ(metadata_value(e, "name"), "block");
  EXPECT_EQ(metadata_value(e, "tick"), "7");
  EXPECT_EQ(metadata_value(e, "outcome"), "crack");
  EXPECT_EQ(metadata_value(e, "springs_elastic"), "2");
  EXPECT_EQ(metadata_value(e, "springs_yielded"), "1");
  EXPECT_EQ(metadata_value(e, "springs_broken"), "1");

  // Two lines: elastic springs 0-1 and 3-4 in cyan, yielded 1-2 in red; broken 2-3 left out.
  ASSERT_EQ(e.lines.size(), 2u);
  auto segments = [](const LinePrimitive& l) {
    std::set<std::pair<double, double>> s;  // x of both ends (masses sit at x = 0.01 i)
    EXPECT_EQ(l.type, LineType::kLineList);
    EXPECT_EQ(l.indices.size() % 2, 0u);
    for (std::size_t k = 0; k + 1 < l.indices.size(); k += 2) {
      EXPECT_LT(l.indices[k + 1], l.points.size());
      s.insert({l.points[l.indices[k]].x, l.points[l.indices[k + 1]].x});
    }
    return s;
  };
  const auto elastic = segments(e.lines[0]), yielded = segments(e.lines[1]);
  EXPECT_EQ(elastic, (std::set<std::pair<double, double>>{{0.0, double{0.01f}},
                                                          {double{0.03f}, double{0.04f}}}));
  EXPECT_EQ(yielded, (std::set<std::pair<double, double>>{{double{0.01f}, double{0.02f}}}));
  EXPECT_EQ(e.lines[1].points.size(), 2u) << "a line holds only the points it uses";
  EXPECT_GT(e.lines[1].color.r, 0.9);  // red
  EXPECT_LT(e.lines[0].color.r, 0.1);  // cyan
  EXPECT_TRUE(e.lines[0].scale_invariant);

  // Masses as spheres, at the float positions exactly, 0.15 spacings wide.
  ASSERT_EQ(e.spheres.size(), 5u);
  for (std::uint32_t i = 0; i < 5; ++i) {
    EXPECT_EQ(e.spheres[i].pose.position.x, double{body.positions[i].x});
    EXPECT_EQ(e.spheres[i].pose.position.z, double{body.positions[i].z});
    EXPECT_DOUBLE_EQ(e.spheres[i].size.x, 0.0015);
  }
  EXPECT_EQ(b.stats().messages[0], 1u);
  EXPECT_EQ(b.stats().states_unmatched, 1u);
}

TEST(SceneBuilder, StatesAreThinnedToTheRateOfSimulatedTime) {
  for (const int every : {1, 10, 40}) {
    SceneBuilder b;  // 30 Hz, dt 1 ms until a SceneInfo says otherwise
    RowBody one(1, 3), two(2, 3);
    feed(b, kudaku_TOPIC_BODY_TOPOLOGY, one.topology());
    feed(b, kudaku_TOPIC_BODY_TOPOLOGY, two.topology());
    std::vector<std::uint64_t> kept_one, kept_two;
    for (std::uint64_t tick = 0; tick < 2000; tick += every) {
      bool k1 = false, k2 = false;
      const auto o1 = feed(b, kudaku_TOPIC_BODY_STATE, one.state(tick), kT0, &k1);
      const auto o2 = feed(b, kudaku_TOPIC_BODY_STATE, two.state(tick), kT0, &k2);
      EXPECT_EQ(o1.size(), k1 ? 1u : 0u);
      EXPECT_EQ(o2.size(), k2 ? 1u : 0u);
      if (k1) kept_one.push_back(tick);
      if (k2) kept_two.push_back(tick);
    }
    // 2 s at 30 Hz: 60 frames, each with one state (every 40 ticks is 25 Hz: all of them).
    EXPECT_EQ(kept_one.size(), every == 40 ? 50u : 60u) << "every " << every;
    EXPECT_EQ(kept_one, kept_two) << "the bodies are kept at the same ticks";
    for (std::size_t i = 1; i < kept_one.size(); ++i)
      EXPECT_GT(std::floor(kept_one[i] * (0.001 * 30.0)),
                std::floor(kept_one[i - 1] * (0.001 * 30.0)));
  }
}

TEST(SceneBuilder, RateZeroKeepsEveryStateAndSceneInfoSetsTheTickLength) {
  SceneOptions all;
  all.rate_hz = 0;
  SceneBuilder every(all);
  RowBody body(1, 3);
  feed(every, kudaku_TOPIC_BODY_TOPOLOGY, body.topology());
  for (std::uint64_t t = 0; t < 100; ++t)
    EXPECT_EQ(feed(every, kudaku_TOPIC_BODY_STATE, body.state(t)).size(), 1u);

  // dt = 2 ms: 1000 ticks are 2 s, so 60 frames at 30 Hz.
  SceneBuilder b;
  kudaku_SceneInfo info{};
  info.dt = 0.002;
  char empty[] = "";
  info.server_version = info.scene_path = info.scene_yaml = empty;
  feed(b, kudaku_TOPIC_SCENE_INFO, encode_sample(info));
  feed(b, kudaku_TOPIC_BODY_TOPOLOGY, body.topology());
  int kept = 0;
  for (std::uint64_t t = 0; t < 1000; ++t)
    kept += static_cast<int>(feed(b, kudaku_TOPIC_BODY_STATE, body.state(t)).size());
  EXPECT_EQ(kept, 60);
  // An absurd dt is ignored (the 2 ms stays).
  info.dt = std::numeric_limits<double>::quiet_NaN();
  feed(b, kudaku_TOPIC_SCENE_INFO, encode_sample(info));
  kept = 0;
  for (std::uint64_t t = 1000; t < 2000; ++t)
    kept += static_cast<int>(feed(b, kudaku_TOPIC_BODY_STATE, body.state(t)).size());
  EXPECT_EQ(kept, 60);
}

TEST(SceneBuilder, ANewGenerationClearsTheSceneAndOldStatesAreDropped) {
  SceneBuilder b;
  RowBody body(1, 3);
  feed(b, kudaku_TOPIC_BODY_TOPOLOGY, body.topology());
  EXPECT_EQ(feed(b, kudaku_TOPIC_BODY_TOPOLOGY, body.topology()).size(), 0u)
      << "the same generation again: no clearing";
  EXPECT_EQ(feed(b, kudaku_TOPIC_BODY_STATE, body.state(500)).size(), 1u);
  body.generation = 2;
  const auto out = feed(b, kudaku_TOPIC_BODY_TOPOLOGY, body.topology());
  ASSERT_EQ(out.size(), 2u);  // a deletion of everything on foxglove/bodies and foxglove/tools
  EXPECT_EQ(out[0].channel, SceneChannel::kBodies);
  EXPECT_EQ(out[1].channel, SceneChannel::kTools);
  for (const auto& m : out) {
    const SceneUpdate clear = decode_update(m);
    ASSERT_EQ(clear.deletions.size(), 1u);
    EXPECT_EQ(clear.deletions[0].type, DeletionType::kAll);
    EXPECT_TRUE(clear.entities.empty());
  }
  // Tick 0 of the new generation is drawn although tick 500 was the last one kept.
  EXPECT_EQ(feed(b, kudaku_TOPIC_BODY_STATE, body.state(0)).size(), 1u);
  body.generation = 1;
  EXPECT_EQ(feed(b, kudaku_TOPIC_BODY_STATE, body.state(600)).size(), 0u);
  EXPECT_EQ(b.stats().states_unmatched, 1u);
  EXPECT_EQ(b.stats().generations, 2u);
}

TEST(SceneBuilder, HostileSamplesAreDroppedAndCounted) {
  SceneBuilder b;
  RowBody body(1, 4);
  // A topology whose spring names mass 9 of 4: that spring is dropped, the rest kept.
  body.springs[1] = {1, 9};
  feed(b, kudaku_TOPIC_BODY_TOPOLOGY, body.topology());
  EXPECT_EQ(b.stats().springs_dropped, 1u);
  // A state with one position too few: no message.
  body.positions.pop_back();
  EXPECT_TRUE(feed(b, kudaku_TOPIC_BODY_STATE, body.state(0)).empty());
  EXPECT_EQ(b.stats().states_unmatched, 1u);
  body.positions.push_back({0.03f, 0.5f, 0.25f});
  // A NaN position: its sphere and its springs are left out, the rest drawn.
  body.positions[3].y = std::numeric_limits<float>::quiet_NaN();
  const auto out = feed(b, kudaku_TOPIC_BODY_STATE, body.state(100));
  ASSERT_EQ(out.size(), 1u);
  const SceneUpdate u = decode_update(out[0]);
  EXPECT_EQ(u.entities[0].spheres.size(), 3u);
  ASSERT_EQ(u.entities[0].lines.size(), 1u);
  EXPECT_EQ(u.entities[0].lines[0].indices.size(), 2u);  // only 0-1 (1-9 dropped, 2-3 NaN)
  EXPECT_EQ(b.stats().nonfinite, 1u);
  // Bytes that are not a BodyState (cut in half), and garbage for every topic.
  auto cut = body.state(200);
  cut.resize(cut.size() / 2);
  EXPECT_TRUE(feed(b, kudaku_TOPIC_BODY_STATE, cut).empty());
  const std::vector<std::uint8_t> junk = {0x00, 0x01, 0x00, 0x00, 0xff, 0xff, 0xff, 0xff, 0x01};
  for (const char* topic : {kudaku_TOPIC_BODY_TOPOLOGY, kudaku_TOPIC_BODY_STATE,
                            kudaku_TOPIC_TOOL_FEEDBACK, kudaku_TOPIC_TOOL_INPUT,
                            kudaku_TOPIC_SCENE_INFO})
    EXPECT_TRUE(feed(b, topic, junk).empty()) << topic;
  EXPECT_EQ(b.stats().undecodable, 6u);
  // A topology of 20 million masses is refused before anything is allocated for it.
  RowBody huge(5, 2);
  kudaku_BodyTopology t{};
  t.body_id = 5;
  t.generation = 1;
  char name[] = "huge";
  t.name = name;
  t.mass_count = 20'000'000;
  feed(b, kudaku_TOPIC_BODY_TOPOLOGY, encode_sample(t));
  EXPECT_EQ(b.stats().topologies_refused, 1u);
}

kudaku_ToolFeedback feedback(std::uint64_t tick, double fx, double fy, double fz) {
  kudaku_ToolFeedback f{};
  f.tool_id = 2;
  f.tick = tick;
  f.force[0] = fx;
  f.force[1] = fy;
  f.force[2] = fz;
  f.contact_count = 3;
  f.flags = kudaku_TOOL_FLAG_CLAMPED;
  return f;
}

// Rotates v by the unit quaternion q.
Vector3 rotate(const Quaternion& q, const Vector3& v) {
  const double tx = 2 * (q.y * v.z - q.z * v.y), ty = 2 * (q.z * v.x - q.x * v.z),
               tz = 2 * (q.x * v.y - q.y * v.x);
  return {v.x + q.w * tx + (q.y * tz - q.z * ty), v.y + q.w * ty + (q.z * tx - q.x * tz),
          v.z + q.w * tz + (q.x * ty - q.y * tx)};
}

TEST(SceneBuilder, ToolForceIsAnArrowFromTheToolCentroid) {
  SceneBuilder b;
  RowBody tool(2, 3, true);  // masses at x 0, 0.01, 0.02; y 0.5; z 0.5
  feed(b, kudaku_TOPIC_BODY_TOPOLOGY, tool.topology());
  feed(b, kudaku_TOPIC_BODY_STATE, tool.state(0));
  for (const Vector3 f : {Vector3{0, 0, 2}, Vector3{-1.5, 0, 0}, Vector3{0.3, -0.4, 1.2}}) {
    static std::uint64_t tick = 0;
    tick += 100;
    const auto out =
        feed(b, kudaku_TOPIC_TOOL_FEEDBACK, encode_sample(feedback(tick, f.x, f.y, f.z)));
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].channel, SceneChannel::kTools);
    const SceneUpdate u = decode_update(out[0]);
    ASSERT_EQ(u.entities.size(), 1u);
    const SceneEntity& e = u.entities[0];
    EXPECT_EQ(e.id, "tool_2");
    EXPECT_EQ(metadata_value(e, "contacts"), "3");
    EXPECT_EQ(metadata_value(e, "flags"), "CLAMPED");
    ASSERT_EQ(e.arrows.size(), 1u);
    const ArrowPrimitive& a = e.arrows[0];
    EXPECT_NEAR(a.pose.position.x, 0.01, 1e-7);
    EXPECT_NEAR(a.pose.position.y, 0.5, 1e-7);
    EXPECT_NEAR(a.pose.position.z, 0.5, 1e-7);
    const double mag = std::sqrt(f.x * f.x + f.y * f.y + f.z * f.z);
    EXPECT_NEAR(a.shaft_length + a.head_length, 0.05 * mag, 1e-12);
    const Vector3 dir = rotate(a.pose.orientation, {1, 0, 0});
    EXPECT_NEAR(dir.x, f.x / mag, 1e-12);
    EXPECT_NEAR(dir.y, f.y / mag, 1e-12);
    EXPECT_NEAR(dir.z, f.z / mag, 1e-12);
  }
  // No force, or a NaN one: the entity stays (it replaces the last arrow) without an arrow.
  for (const double fx : {0.0, std::numeric_limits<double>::quiet_NaN()}) {
    static std::uint64_t tick = 1000;
    tick += 100;
    const auto out = feed(b, kudaku_TOPIC_TOOL_FEEDBACK, encode_sample(feedback(tick, fx, 0, 0)));
    ASSERT_EQ(out.size(), 1u);
    EXPECT_TRUE(decode_update(out[0]).entities[0].arrows.empty());
  }
  EXPECT_EQ(b.stats().nonfinite, 1u);
  // Feedback within the same frame of simulated time is thinned.
  EXPECT_TRUE(feed(b, kudaku_TOPIC_TOOL_FEEDBACK, encode_sample(feedback(1201, 0, 0, 1))).empty());
}

TEST(SceneBuilder, ToolInputIsAFrameTransformInFoxgloveQuaternionOrder) {
  SceneBuilder b;
  kudaku_ToolInput in{};
  in.tool_id = 2;
  in.tick = 10;
  in.generation = 1;
  in.position[0] = 0.0021;
  in.position[1] = -0.0013;
  in.position[2] = 0.07;
  // (w, x, y, z) = 2 * (0.5, 0.5, 0.5, 0.5): not unit, normalised on the way.
  for (int k = 0; k < 4; ++k) in.orientation[k] = 1.0;
  const auto out = feed(b, kudaku_TOPIC_TOOL_INPUT, encode_sample(in));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].channel, SceneChannel::kTransforms);
  FrameTransform t;
  std::string error;
  ASSERT_TRUE(decode(out[0].cdr, t, error)) << error;
  EXPECT_EQ(t.parent_frame_id, "world");
  EXPECT_EQ(t.child_frame_id, "tool_2");
  EXPECT_EQ(t.translation.x, 0.0021);
  EXPECT_EQ(t.translation.z, 0.07);
  EXPECT_DOUBLE_EQ(t.rotation.w, 0.5);
  EXPECT_DOUBLE_EQ(t.rotation.x, 0.5);
  // A NaN position or a zero quaternion makes no transform.
  in.tick = 500;
  in.position[1] = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(feed(b, kudaku_TOPIC_TOOL_INPUT, encode_sample(in)).empty());
  in.position[1] = 0;
  for (double& q : in.orientation) q = 0;
  EXPECT_TRUE(feed(b, kudaku_TOPIC_TOOL_INPUT, encode_sample(in)).empty());
  EXPECT_EQ(b.stats().nonfinite, 2u);
}

TEST(SceneBuilder, UnwantedChannelsAreNotBuiltButTheirStateIsKept) {
  SceneBuilder b;
  RowBody tool(2, 3, true);
  feed(b, kudaku_TOPIC_BODY_TOPOLOGY, tool.topology());
  b.set_wanted(SceneChannel::kBodies, false);
  b.set_wanted(SceneChannel::kTools, false);
  bool kept = false;
  EXPECT_TRUE(feed(b, kudaku_TOPIC_BODY_STATE, tool.state(0), kT0, &kept).empty());
  EXPECT_TRUE(kept) << "the thinning still decides (kudaku-bridge forwards the native sample)";
  EXPECT_TRUE(feed(b, kudaku_TOPIC_BODY_STATE, tool.state(1), kT0, &kept).empty());
  EXPECT_FALSE(kept);
  EXPECT_TRUE(feed(b, kudaku_TOPIC_TOOL_FEEDBACK, encode_sample(feedback(0, 0, 0, 1))).empty());
  // Wanted again: the next frame's messages come, the arrow from the centroid kept meanwhile.
  b.set_wanted(SceneChannel::kBodies, true);
  b.set_wanted(SceneChannel::kTools, true);
  EXPECT_EQ(feed(b, kudaku_TOPIC_BODY_STATE, tool.state(40)).size(), 1u);
  const auto out = feed(b, kudaku_TOPIC_TOOL_FEEDBACK, encode_sample(feedback(40, 0, 0, 1)));
  ASSERT_EQ(out.size(), 1u);
  const SceneUpdate u = decode_update(out[0]);
  ASSERT_EQ(u.entities[0].arrows.size(), 1u);
  EXPECT_NEAR(u.entities[0].arrows[0].pose.position.x, 0.01, 1e-7);
}

TEST(SceneBuilder, OptionsAreValidatedWithTheirRange) {
  SceneOptions o;
  EXPECT_EQ(validate(o), "");
  o.rate_hz = -1;
  EXPECT_NE(validate(o).find("0..1000"), std::string::npos);
  o = {};
  o.force_scale_m_per_n = 0;
  EXPECT_NE(validate(o).find("force scale"), std::string::npos);
  o = {};
  o.world_frame = "";
  EXPECT_NE(validate(o), "");
}

// A body's surface (kudaku/BodySurface): triangle lists instead of the wire frame, the outside and
// the crack faces apart, yielded masses tinted; the wire frame with `wire`; a surface that does
// not fit the body (a mass out of range) is not drawn.
TEST(SceneBuilder, BodiesWithASurfaceAreSolids) {
  RowBody body(1, 5);
  auto surface = [&](std::uint32_t revision, std::vector<kudaku_SurfaceTriangle> tris) {
    kudaku_BodySurface f{};
    f.body_id = 1;
    f.generation = body.generation;
    f.tick = 1;
    f.revision = f.base_revision = revision;
    f.full = true;
    f.triangle_count = static_cast<std::uint32_t>(tris.size());
    f.added._buffer = tris.data();
    f.added._length = f.added._maximum = f.triangle_count;
    return encode_sample(f);
  };
  for (const bool wire : {false, true}) {
    SceneOptions o;
    o.wire = wire;
    SceneBuilder b(o);
    feed(b, kudaku_TOPIC_BODY_TOPOLOGY, body.topology());
    feed(b, kudaku_TOPIC_BODY_SURFACE,
         surface(0, {{0, 0, 1, 2, kudaku_SURFACE_OUTSIDE}, {1, 1, 2, 3, kudaku_SURFACE_OUTSIDE},
                     {2, 2, 3, 4, kudaku_SURFACE_CRACK}}));
    body.states = {kudaku_SPRING_YIELDED, kudaku_SPRING_ELASTIC, kudaku_SPRING_ELASTIC,
                   kudaku_SPRING_ELASTIC};
    const auto out = feed(b, kudaku_TOPIC_BODY_STATE, body.state(3));
    ASSERT_EQ(out.size(), 1u);
    const SceneEntity e = decode_update(out[0]).entities.at(0);
    ASSERT_EQ(e.triangles.size(), 2u);
    const TriangleListPrimitive& outside = e.triangles[0];
    const TriangleListPrimitive& crack = e.triangles[1];
    EXPECT_EQ(outside.indices.size(), 6u);
    EXPECT_EQ(crack.indices.size(), 3u);
    EXPECT_EQ(outside.color.b, kSurfaceColor.b);
    EXPECT_EQ(crack.color.r, kCrackColor.r);
    ASSERT_EQ(outside.colors.size(), outside.points.size());
    // Masses 0 and 1 have the yielded spring: tinted red; 3 is not.
    for (std::size_t k = 0; k < outside.points.size(); ++k) {
      const bool yielded = outside.points[k].x < 0.015;
      EXPECT_EQ(outside.colors[k].r > kSurfaceColor.r + 0.1, yielded) << "point " << k;
    }
    EXPECT_EQ(e.lines.empty(), !wire);
    EXPECT_EQ(e.spheres.empty(), !wire);
    EXPECT_EQ(metadata_value(e, "surface_revision"), "0");
    EXPECT_EQ(metadata_value(e, "surface_triangles"), "3");
  }
  {
    // Drawn solid, a mass a break left without springs (mass 4) is still a sphere, the only one.
    SceneBuilder b;
    feed(b, kudaku_TOPIC_BODY_TOPOLOGY, body.topology());
    feed(b, kudaku_TOPIC_BODY_SURFACE, surface(0, {{0, 0, 1, 2, kudaku_SURFACE_OUTSIDE}}));
    body.states = {kudaku_SPRING_ELASTIC, kudaku_SPRING_ELASTIC, kudaku_SPRING_ELASTIC,
                   kudaku_SPRING_BROKEN};
    const auto out = feed(b, kudaku_TOPIC_BODY_STATE, body.state(4));
    ASSERT_EQ(out.size(), 1u);
    const SceneEntity e = decode_update(out[0]).entities.at(0);
    EXPECT_EQ(e.triangles.size(), 1u);
    EXPECT_TRUE(e.lines.empty());
    ASSERT_EQ(e.spheres.size(), 1u);
    EXPECT_FLOAT_EQ(static_cast<float>(e.spheres[0].pose.position.x), body.positions[4].x);
  }
  {
    // An empty surface (a body with no whole cell): its wire frame.
    SceneBuilder b;
    feed(b, kudaku_TOPIC_BODY_TOPOLOGY, body.topology());
    feed(b, kudaku_TOPIC_BODY_SURFACE, surface(0, {}));
    const auto out = feed(b, kudaku_TOPIC_BODY_STATE, body.state(5));
    ASSERT_EQ(out.size(), 1u);
    const SceneEntity e = decode_update(out[0]).entities.at(0);
    EXPECT_TRUE(e.triangles.empty());
    EXPECT_FALSE(e.lines.empty());
    EXPECT_EQ(e.spheres.size(), body.n);
  }
  // A surface naming a mass the body does not have: the wire frame instead.
  SceneBuilder b;
  feed(b, kudaku_TOPIC_BODY_TOPOLOGY, body.topology());
  feed(b, kudaku_TOPIC_BODY_SURFACE, surface(0, {{0, 0, 1, 9, kudaku_SURFACE_OUTSIDE}}));
  const auto out = feed(b, kudaku_TOPIC_BODY_STATE, body.state(3));
  ASSERT_EQ(out.size(), 1u);
  const SceneEntity e = decode_update(out[0]).entities.at(0);
  EXPECT_TRUE(e.triangles.empty());
  EXPECT_FALSE(e.lines.empty());
}

}  // namespace
}  // namespace kudaku::foxglove
