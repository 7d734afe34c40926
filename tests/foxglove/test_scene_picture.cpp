// Pictures of the derived channels (client_examples/foxglove/scene_picture.hpp and
// server/render/render_scene.hpp): a recording of derived messages replayed to a moment as the
// 3D panel would hold it (replacement by id, deletions), its primitives, and pixels of the
// primitives' own colours where the camera puts them.
#include "foxglove/scene_picture.hpp"

#include "foxglove/scene_builder.hpp"
#include "recorder/mcap_writer.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>

namespace kudaku::foxglove {
namespace {

constexpr std::uint64_t kT0 = 1'765'000'000'000'000'000;

SceneEntity body(const std::string& id, double x, std::size_t springs) {
  SceneEntity e;
  e.id = id;
  e.frame_id = "world";
  e.metadata = {{"name", id}, {"tick", "1"}};
  LinePrimitive l;
  l.color = kYieldedColor;
  for (std::size_t k = 0; k <= springs; ++k) l.points.push_back({x, 0.01 * k, 0});
  for (std::uint32_t k = 0; k < springs; ++k) {
    l.indices.push_back(k);
    l.indices.push_back(k + 1);
  }
  e.lines.push_back(l);
  SpherePrimitive s;
  s.pose.position = {x, 0, 0};
  s.size = {0.002, 0.002, 0.002};
  e.spheres.push_back(s);
  return e;
}

// foxglove/bodies: body_a at 0 s, body_b at 1 s, body_a replaced at 2 s, everything deleted
// at 3 s and body_c at 4 s; a tool arrow at 1 s on foxglove/tools.
std::string write_recording() {
  const std::string path = std::string(KUDAKU_TEST_TMP) + "/picture.mcap";
  std::filesystem::create_directories(KUDAKU_TEST_TMP);
  recorder::mcap::Writer w(path);
  const std::string_view idl = foxglove_idl_text();
  const std::span<const std::uint8_t> text(reinterpret_cast<const std::uint8_t*>(idl.data()),
                                           idl.size());
  const auto schema = w.add_schema("foxglove::SceneUpdate", "omgidl", text);
  const auto bodies = w.add_channel(schema, "foxglove/bodies", "cdr");
  const auto tools = w.add_channel(schema, "foxglove/tools", "cdr");
  std::vector<std::uint8_t> cdr;
  std::uint32_t seq = 0;
  auto put = [&](std::uint16_t ch, double t, const SceneUpdate& u) {
    encode(u, cdr);
    const auto ns = kT0 + static_cast<std::uint64_t>(t * 1e9);
    w.write_message(ch, ++seq, ns, ns, cdr);
  };
  put(bodies, 0, {{}, {body("body_a", 0, 3)}});
  put(bodies, 1, {{}, {body("body_b", 0.1, 2)}});
  SceneEntity tool;
  tool.id = "tool_1";
  ArrowPrimitive a;
  a.pose.position = {0, 0, 0.05};
  a.pose.orientation = {0, -0.70710678118654752, 0, 0.70710678118654752};  // +x onto +z
  a.shaft_length = 0.03;
  a.head_length = 0.01;
  a.color = kForceColor;
  tool.arrows.push_back(a);
  put(tools, 1, {{}, {tool}});
  put(bodies, 2, {{}, {body("body_a", 0, 5)}});
  put(bodies, 3, {{{{}, DeletionType::kAll, ""}}, {}});
  put(bodies, 4, {{}, {body("body_c", 0, 1)}});
  w.close();
  return path;
}

TEST(ScenePicture, TheSceneAtAMomentIsWhatThePanelWouldHold) {
  const std::string path = write_recording();
  auto at = scene_at(path, 0.5);
  ASSERT_EQ(at.bodies.size(), 1u);
  EXPECT_EQ(primitives(at).segments.size(), 3u);
  at = scene_at(path, 1.5);
  EXPECT_EQ(at.bodies.size(), 2u);
  ASSERT_EQ(at.tools.size(), 1u);
  at = scene_at(path, 2.5);
  ASSERT_EQ(at.bodies.size(), 2u);
  const auto p = primitives(at);
  EXPECT_EQ(p.segments.size(), 5u + 2u) << "body_a replaced by its 5-spring version";
  EXPECT_EQ(p.spheres.size(), 2u);
  ASSERT_EQ(p.arrows.size(), 1u);
  EXPECT_NEAR(p.arrows[0].tip_m.z(), 0.09, 1e-12) << "length 0.04 along +z from z = 0.05";
  EXPECT_NEAR(p.arrows[0].tip_m.x(), 0.0, 1e-12);
  at = scene_at(path, 3.5);
  EXPECT_TRUE(at.bodies.empty()) << "deleted";
  at = scene_at(path, -1);
  ASSERT_EQ(at.bodies.size(), 1u);
  EXPECT_EQ(at.bodies.begin()->first, "body_c");
  EXPECT_EQ(at.updates, 6u);
  EXPECT_THROW(scene_at(std::string(KUDAKU_TEST_TMP) + "/missing.mcap", 0), std::runtime_error);
}

TEST(ScenePicture, PrimitivesAreDrawnInTheirColoursWhereTheCameraPutsThem) {
  render::ScenePrimitives s;
  const render::Rgb red{0.92, 0.12, 0.10}, gold{1.0, 0.85, 0.10}, white{0.9, 0.9, 0.9};
  s.segments.push_back({{-0.05, 0, 0}, {0.05, 0, 0}, red});
  s.spheres.push_back({{0, 0.04, 0}, white, 0.01});
  s.arrows.push_back({{0, -0.04, 0}, {0, -0.04, 0.05}, gold, 0.01});
  render::RenderOptions o;
  o.width = 400;
  o.height = 300;
  o.overlay = false;
  o.line_width_px = 4;
  o.camera.azimuth_deg = 0;  // looking along -x: world y to the right, z up
  o.camera.elevation_deg = 0;
  const render::Image img = render::render_scene(s, o);
  render::Frame f;
  f.position_m = {{-0.05, 0, 0}, {0.05, 0, 0}, {0, 0.04, 0}, {0, -0.04, 0}, {0, -0.04, 0.05}};
  const render::View view = render::make_view(f, [&] {
    auto b = o;
    b.draw_masses = false;
    return b;
  }());
  auto pixel_at = [&](const render::Vec3& p) {
    const auto px = view.project(p);
    return img.rgb(static_cast<int>(px.x), static_cast<int>(px.y));
  };
  auto near = [](std::uint32_t got, const render::Rgb& c) {
    const int r = (got >> 16) & 0xff, g = (got >> 8) & 0xff, b = got & 0xff;
    return std::abs(r - c.r * 255) < 30 && std::abs(g - c.g * 255) < 30 &&
           std::abs(b - c.b * 255) < 30;
  };
  // The segment runs along x, seen end on: its pixel is at the image centre.
  EXPECT_TRUE(near(pixel_at({0, 0, 0}), red)) << std::hex << pixel_at({0, 0, 0});
  EXPECT_TRUE(near(pixel_at({0, 0.04, 0}), white)) << std::hex << pixel_at({0, 0.04, 0});
  EXPECT_TRUE(near(pixel_at({0, -0.04, 0.02}), gold)) << std::hex << pixel_at({0, -0.04, 0.02});
  EXPECT_FALSE(near(pixel_at({0, 0.02, 0.03}), red)) << "background between them";
}

// The saved layout (config/foxglove/kudaku-layout.json, docs/foxglove.md) shows the derived
// channels by their names and follows the frame they are in.
TEST(FoxgloveLayout, ShowsEveryDerivedChannelInTheWorldFrame) {
  std::ifstream in(std::string(KUDAKU_SOURCE_DIR) + "/config/foxglove/kudaku-layout.json");
  ASSERT_TRUE(in.good());
  const auto layout = nlohmann::json::parse(in);
  const std::string panel = layout.at("layout");
  const auto& three_d = layout.at("configById").at(panel);
  EXPECT_EQ(panel.rfind("3D!", 0), 0u) << "a 3D panel";
  EXPECT_EQ(three_d.at("followTf"), SceneOptions{}.world_frame);
  EXPECT_EQ(three_d.at("topics").size(), kSceneChannelCount);
  for (const auto& c : kSceneChannels)
    EXPECT_TRUE(three_d.at("topics").at(c.topic).at("visible").get<bool>()) << c.topic;
  // The bodies are solids (triangle lists): no outline drawn around every primitive.
  EXPECT_FALSE(three_d.at("topics").at("foxglove/bodies").at("showOutlines").get<bool>());
}

}  // namespace
}  // namespace kudaku::foxglove
