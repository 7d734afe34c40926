// kudaku_render's solids (Style::kSolid, docs/reproduction.md): a box before and after a cut,
// looked at by its pixels. The intact box: the lit surface colour, no crack shade, no background
// enclosed by the drawing (a closed solid, where the wire frame shows the background between its
// springs). Cut across its middle height with the upper half lifted: the crack faces appear.
#include <gtest/gtest.h>

#include <cstdint>

#include "core/world.hpp"
#include "cut_box.hpp"
#include "render/render_world.hpp"
#include "solid_picture.hpp"

namespace kudaku::render {
namespace {

// The rendered image, looked at by its pixels (tests/support/solid_picture.hpp).
test::SolidLook look(const Image& img) {
  return test::look_at_solids(img.width, img.height, [&](int x, int y) { return img.rgb(x, y); });
}

TEST(RenderSolids, ABoxIsClosedBeforeACutAndShowsItsCrackFacesAfter) {
  core::World w(test::free_box(7, 7, 5));
  RenderOptions o;
  o.width = 400;
  o.height = 300;
  o.overlay = false;
  o.draw_floor = false;
  o.style = Style::kSolid;
  Frame intact = frame_from_world(w.model(), w.state());
  ASSERT_EQ(intact.triangles.size(), w.surface().size());
  for (const Triangle& t : intact.triangles) EXPECT_FALSE(t.crack);
  const test::SolidLook a = look(render(intact, o));
  EXPECT_GT(a.body, 400 * 300 / 10);
  EXPECT_GT(a.surface, a.body * 9 / 10);
  EXPECT_EQ(a.crack, 0);
  EXPECT_EQ(a.holes, 0) << "background seen through the closed box";
  o.style = Style::kWire;
  EXPECT_GT(look(render(intact, o)).holes, a.body / 5) << "the wire frame should show gaps";

  core::State s = w.state();
  const double zc = test::middle_height(s.position_m);
  test::springs_across(w.model(), s.position_m, zc, [&](core::Index k) { s.spring_connected[k] = 0; });
  for (auto& p : s.position_m)
    if (p.z() > zc) p.z() += 0.03;
  w.set_state(s);
  Frame cut = frame_from_world(w.model(), w.state());
  ASSERT_EQ(cut.triangles.size(), w.surface().size());
  o.style = Style::kSolid;
  const test::SolidLook c = look(render(cut, o));
  EXPECT_GT(c.crack, c.body / 20) << "no crack faces in the gap";
  EXPECT_GT(c.surface, c.body / 2);
  // Deterministic, as the wire frame is.
  EXPECT_EQ(render_png(cut, o), render_png(cut, o));
}

}  // namespace
}  // namespace kudaku::render
