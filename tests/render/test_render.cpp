// kudaku_render: colours where springs are drawn, nothing where broken springs were, painter's
// order, determinism, and the frame built from the physics core.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "config/scene_loader.hpp"
#include "core/world.hpp"
#include "render/render_world.hpp"

namespace kudaku::render {
namespace {

struct Colour {
  int r, g, b;
};
Colour split(std::uint32_t rgb) {
  return {static_cast<int>((rgb >> 16) & 0xFF), static_cast<int>((rgb >> 8) & 0xFF),
          static_cast<int>(rgb & 0xFF)};
}
// Hue classes with margins, so anti-aliasing and depth cueing do not decide the outcome.
bool is_cyan(std::uint32_t rgb) {
  const Colour c = split(rgb);
  return c.g > 120 && c.b > 120 && c.r < 70;
}
bool is_red(std::uint32_t rgb) {
  const Colour c = split(rgb);
  return c.r > 150 && c.g < 80 && c.b < 80;
}
bool is_spring_colour(std::uint32_t rgb) {
  const Colour c = split(rgb);
  // Anything visibly tinted towards cyan or red against the grey background.
  return (c.g - c.r > 25 && c.b - c.r > 25) || (c.r - c.g > 25 && c.r - c.b > 25);
}

std::uint32_t pixel_at(const Image& img, const View& v, const Vec3& p) {
  const View::Pixel px = v.project(p);
  return img.rgb(static_cast<int>(px.x), static_cast<int>(px.y));
}

// Three parallel springs 0.1 m long, 0.05 m apart in y: elastic, yielded, broken.
Frame three_springs() {
  Frame f;
  f.position_m = {Vec3(0, 0, 0), Vec3(0.1, 0, 0), Vec3(0, 0.05, 0),
                  Vec3(0.1, 0.05, 0), Vec3(0, 0.1, 0), Vec3(0.1, 0.1, 0)};
  f.spring_a = {0, 2, 4};
  f.spring_b = {1, 3, 5};
  f.spring_state = {kElastic, kYielded, kBroken};
  f.body_of_mass = {0, 0, 0, 0, 0, 0};
  f.body_name = {"lattice"};
  f.title = "three springs";
  return f;
}

RenderOptions plain(double elevation_deg = 90.0) {
  RenderOptions o;
  o.width = 400;
  o.height = 300;
  o.overlay = false;
  o.draw_floor = false;
  o.depth_cue = false;
  o.line_width_px = 3.0;
  o.camera.elevation_deg = elevation_deg;
  return o;
}

Vec3 lerp(const Vec3& a, const Vec3& b, double t) { return a + (b - a) * t; }

TEST(Render, ElasticCyanYieldedRedBrokenNotDrawn) {
  for (double elevation : {90.0, 25.0, -30.0}) {
    SCOPED_TRACE(elevation);
    const Frame f = three_springs();
    const RenderOptions o = plain(elevation);
    const Image img = render(f, o);
    ASSERT_EQ(img.width, 400);
    ASSERT_EQ(img.height, 300);
    const View v = make_view(f, o);
    const std::uint32_t bg = img.rgb(1, 1);
    EXPECT_FALSE(is_spring_colour(bg));
    for (double t = 0.2; t <= 0.8; t += 0.05) {
      EXPECT_TRUE(is_cyan(pixel_at(img, v, lerp(f.position_m[0], f.position_m[1], t))))
          << std::hex << pixel_at(img, v, lerp(f.position_m[0], f.position_m[1], t));
      EXPECT_TRUE(is_red(pixel_at(img, v, lerp(f.position_m[2], f.position_m[3], t))))
          << std::hex << pixel_at(img, v, lerp(f.position_m[2], f.position_m[3], t));
      // Where the broken spring was: the background, exactly.
      EXPECT_EQ(pixel_at(img, v, lerp(f.position_m[4], f.position_m[5], t)), bg);
    }
  }
}

TEST(Render, NoSpringColourAnywhereNearABrokenSpring) {
  // Only a broken spring: no pixel of the image has a spring colour (masses are grey dots).
  Frame f = three_springs();
  f.spring_state = {kBroken, kBroken, kBroken};
  const Image img = render(f, plain(25.0));
  int tinted = 0, lit = 0;
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      tinted += is_spring_colour(img.rgb(x, y));
      lit += img.rgb(x, y) != img.rgb(0, 0);
    }
  }
  EXPECT_EQ(tinted, 0);
  EXPECT_GT(lit, 0) << "the masses are still drawn";
}

TEST(Render, MassesAreDotsAndCanBeHidden) {
  Frame f = three_springs();
  f.spring_state = {kBroken, kBroken, kBroken};
  RenderOptions o = plain();
  o.mass_radius_px = 3.0;
  const View v = make_view(f, o);
  const Image with = render(f, o);
  const Colour c = split(pixel_at(with, v, f.position_m[4]));
  EXPECT_GT(c.r, 180);
  EXPECT_GT(c.g, 180);
  EXPECT_GT(c.b, 180);
  o.draw_masses = false;
  const Image without = render(f, o);
  EXPECT_EQ(pixel_at(without, v, f.position_m[4]), without.rgb(0, 0));
}

TEST(Render, ToolSpringsAreNotDrawnInTheElasticColour) {
  Frame f = three_springs();
  f.body_of_mass = {0, 0, 1, 1, 1, 1};
  f.body_is_tool = {0, 1};
  f.spring_state = {kElastic, kElastic, kYielded};
  const RenderOptions o = plain();
  const Image img = render(f, o);
  const View v = make_view(f, o);
  const Vec3 mid_body = lerp(f.position_m[0], f.position_m[1], 0.5);
  const Vec3 mid_tool = lerp(f.position_m[2], f.position_m[3], 0.5);
  const Vec3 mid_tool_yielded = lerp(f.position_m[4], f.position_m[5], 0.5);
  EXPECT_TRUE(is_cyan(pixel_at(img, v, mid_body)));
  EXPECT_FALSE(is_spring_colour(pixel_at(img, v, mid_tool)));
  EXPECT_NE(pixel_at(img, v, mid_tool), img.rgb(0, 0));
  EXPECT_TRUE(is_red(pixel_at(img, v, mid_tool_yielded)));
}

TEST(Render, PainterOrderNearerSpringCoversFarther) {
  // Two springs crossing in a top view; the one with the larger z is nearer the eye.
  for (int swap = 0; swap < 2; ++swap) {
    Frame f;
    const double z_elastic = swap ? 0.02 : 0.0, z_yielded = swap ? 0.0 : 0.02;
    f.position_m = {Vec3(-0.05, 0, z_elastic), Vec3(0.05, 0, z_elastic),
                    Vec3(0, -0.05, z_yielded), Vec3(0, 0.05, z_yielded)};
    f.spring_a = {0, 2};
    f.spring_b = {1, 3};
    f.spring_state = {kElastic, kYielded};
    // Listed in both orders: the result must not depend on it.
    for (int reversed = 0; reversed < 2; ++reversed) {
      Frame g = f;
      if (reversed) {
        std::swap(g.spring_a[0], g.spring_a[1]);
        std::swap(g.spring_b[0], g.spring_b[1]);
        std::swap(g.spring_state[0], g.spring_state[1]);
      }
      const RenderOptions o = plain(90.0);
      const Image img = render(g, o);
      const View v = make_view(g, o);
      const View::Pixel a = v.project(Vec3(0, 0, z_elastic)), b = v.project(Vec3(0, 0, z_yielded));
      EXPECT_NEAR(a.x, b.x, 1e-6);
      EXPECT_NEAR(a.y, b.y, 1e-6);
      const std::uint32_t cross = img.rgb(static_cast<int>(a.x), static_cast<int>(a.y));
      if (swap) {
        EXPECT_TRUE(is_cyan(cross)) << std::hex << cross;
      } else {
        EXPECT_TRUE(is_red(cross)) << std::hex << cross;
      }
    }
  }
}

TEST(Render, AutoFramingKeepsEveryMassInside) {
  Frame f = three_springs();
  for (Vec3& p : f.position_m) p = p * 50.0 + Vec3(3, -7, 11);  // far away and large
  for (double az : {0.0, 35.0, 130.0}) {
    RenderOptions o = plain(25.0);
    o.overlay = true;
    o.camera.azimuth_deg = az;
    for (bool persp : {false, true}) {
      o.camera.perspective = persp;
      const View v = make_view(f, o);
      for (const Vec3& p : f.position_m) {
        const View::Pixel px = v.project(p);
        EXPECT_GE(px.x, 0);
        EXPECT_LT(px.x, o.width);
        EXPECT_GE(px.y, 0);
        EXPECT_LT(px.y, o.height);
      }
    }
  }
}

TEST(Render, SameInputSamePngBytes) {
  Frame f = three_springs();
  f.floor_enabled = true;
  f.floor_height_m = -0.01;
  f.body_class = {"crack"};
  f.tick = 123;
  f.time_s = 0.123;
  RenderOptions o;  // everything on: floor, overlay, depth cue
  const std::vector<std::uint8_t> a = render_png(f, o), b = render_png(f, o);
  ASSERT_GT(a.size(), 8u);
  EXPECT_EQ(a, b);
  const std::uint8_t signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  EXPECT_TRUE(std::equal(signature, signature + 8, a.begin()));
  // A different tick changes the overlay, so the bytes.
  f.tick = 124;
  EXPECT_NE(render_png(f, o), a);
}

TEST(Render, RejectsInconsistentInput) {
  Frame f = three_springs();
  f.spring_state.pop_back();
  EXPECT_THROW(render(f, plain()), std::invalid_argument);
  f = three_springs();
  f.spring_b.pop_back();
  EXPECT_THROW(render(f, plain()), std::invalid_argument);
  RenderOptions o = plain();
  o.width = 0;
  EXPECT_THROW(render(three_springs(), o), std::runtime_error);
}

TEST(Render, SkipsOutOfRangeAndNonFinite) {
  Frame f = three_springs();
  f.spring_a.push_back(0);
  f.spring_b.push_back(99);
  f.spring_state.push_back(kElastic);
  f.position_m[5] = Vec3(std::nan(""), 0, 0);
  EXPECT_NO_THROW(render(f, plain()));
  EXPECT_EQ(Image{}.rgb(0, 0), 0u);
}

TEST(FrameFromWorld, SpringStatesFromTheCore) {
  const core::SceneDesc scene =
      config::load_scene_file(std::string(KUDAKU_SOURCE_DIR) + "/config/scenes/drop.yaml");
  core::World w(scene);
  core::State s = w.state();
  ASSERT_GT(s.spring_connected.size(), 3u);
  s.spring_connected[0] = 0;
  s.spring_yield_ratio[1] += 0.01;
  s.tick = 250;
  const Frame f = frame_from_world(w.model(), s);
  EXPECT_EQ(f.spring_state[0], kBroken);
  EXPECT_EQ(f.spring_state[1], kYielded);
  EXPECT_EQ(f.spring_state[2], kElastic);
  EXPECT_EQ(f.position_m.size(), w.model().mass_count());
  EXPECT_EQ(f.spring_a.size(), w.model().spring_count());
  EXPECT_TRUE(f.floor_enabled);
  EXPECT_DOUBLE_EQ(f.time_s, 0.25);
  EXPECT_EQ(f.body_name, w.model().body_names);

  const Frame g = frame_from_world(w);
  ASSERT_EQ(g.body_class.size(), 1u);
  EXPECT_EQ(g.body_class[0], "stability");
}

TEST(FrameFromWorld, DropSceneDrawsCyanOnTheFloor) {
  const core::SceneDesc scene =
      config::load_scene_file(std::string(KUDAKU_SOURCE_DIR) + "/config/scenes/drop.yaml");
  core::World w(scene);
  const Image img = render(frame_from_world(w), RenderOptions{});
  int cyan = 0, red = 0;
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      cyan += is_cyan(img.rgb(x, y));
      red += is_red(img.rgb(x, y));
    }
  }
  EXPECT_GT(cyan, 2000);
  // Only the legend's sample line is red before the impact.
  EXPECT_LT(red, 200);
}

}  // namespace
}  // namespace kudaku::render
