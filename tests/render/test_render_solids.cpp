// kudaku_render's solids (Style::kSolid, docs/reproduction.md): a box before and after a cut,
// looked at by its pixels. The intact box: the lit surface colour, no crack shade, no background
// enclosed by the drawing (a closed solid, where the wire frame shows the background between its
// springs). Cut across its middle height with the upper half lifted: the crack faces appear.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "core/world.hpp"
#include "render/render_world.hpp"

namespace kudaku::render {
namespace {

struct Look {
  long body = 0, crack = 0, surface = 0, holes = 0;
};

Look look(const Image& img) {
  Look l;
  const int w = img.width, h = img.height;
  std::vector<std::uint8_t> bg(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::uint32_t px = img.rgb(x, y);
      const int r = (px >> 16) & 255, g = (px >> 8) & 255, b = px & 255;
      const bool back = std::abs(r - 20) <= 6 && std::abs(g - 23) <= 6 && std::abs(b - 28) <= 6;
      bg[static_cast<std::size_t>(y * w + x)] = back;
      if (back) continue;
      ++l.body;
      if (r > b + 60 && g > b + 20) ++l.crack;
      if (b >= r && b > 60) ++l.surface;
    }
  // Background the border cannot reach over background: seen through the drawing.
  std::vector<std::uint8_t> reached(bg.size(), 0);
  std::vector<int> stack;
  auto push = [&](int x, int y) {
    if (x < 0 || y < 0 || x >= w || y >= h) return;
    const std::size_t i = static_cast<std::size_t>(y * w + x);
    if (!bg[i] || reached[i]) return;
    reached[i] = 1;
    stack.push_back(y * w + x);
  };
  for (int x = 0; x < w; ++x) push(x, 0), push(x, h - 1);
  for (int y = 0; y < h; ++y) push(0, y), push(w - 1, y);
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    push(i % w + 1, i / w), push(i % w - 1, i / w), push(i % w, i / w + 1), push(i % w, i / w - 1);
  }
  for (std::size_t i = 0; i < bg.size(); ++i) l.holes += bg[i] && !reached[i];
  return l;
}

TEST(RenderSolids, ABoxIsClosedBeforeACutAndShowsItsCrackFacesAfter) {
  core::SceneDesc sc;
  sc.floor.enabled = false;
  core::BodyDesc b;
  b.name = "box";
  b.shape = core::Shape::box_by_masses(7, 7, 5);
  sc.bodies.push_back(b);
  core::World w(sc);
  RenderOptions o;
  o.width = 400;
  o.height = 300;
  o.overlay = false;
  o.draw_floor = false;
  o.style = Style::kSolid;
  Frame intact = frame_from_world(w.model(), w.state());
  ASSERT_EQ(intact.triangles.size(), w.surface().size());
  for (const Triangle& t : intact.triangles) EXPECT_FALSE(t.crack);
  const Look a = look(render(intact, o));
  EXPECT_GT(a.body, 400 * 300 / 10);
  EXPECT_GT(a.surface, a.body * 9 / 10);
  EXPECT_EQ(a.crack, 0);
  EXPECT_EQ(a.holes, 0) << "background seen through the closed box";
  o.style = Style::kWire;
  EXPECT_GT(look(render(intact, o)).holes, a.body / 5) << "the wire frame should show gaps";

  core::State s = w.state();
  double lo = 1e9, hi = -1e9;
  for (const auto& p : s.position_m) lo = std::min(lo, p.z()), hi = std::max(hi, p.z());
  const double zc = 0.5 * (lo + hi) + 1e-4;
  for (core::Index k = 0; k < w.model().spring_count(); ++k) {
    const double za = s.position_m[w.model().spring_a[k]].z(), zb = s.position_m[w.model().spring_b[k]].z();
    if ((za - zc) * (zb - zc) < 0) s.spring_connected[k] = 0;
  }
  for (auto& p : s.position_m)
    if (p.z() > zc) p.z() += 0.03;
  w.set_state(s);
  Frame cut = frame_from_world(w.model(), w.state());
  ASSERT_EQ(cut.triangles.size(), w.surface().size());
  o.style = Style::kSolid;
  const Look c = look(render(cut, o));
  EXPECT_GT(c.crack, c.body / 20) << "no crack faces in the gap";
  EXPECT_GT(c.surface, c.body / 2);
  // Deterministic, as the wire frame is.
  EXPECT_EQ(render_png(cut, o), render_png(cut, o));
}

}  // namespace
}  // namespace kudaku::render
