#include "render/render_scene.hpp"

#include "render/cairo_draw.hpp"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <stdexcept>

namespace kudaku::render {
namespace {

bool finite(const Vec3& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

using cairo_draw::ContextPtr;
using cairo_draw::set_rgb;
using cairo_draw::SurfacePtr;

// The Frame that gives the primitives' view and floor: their points as masses, nothing drawn.
Frame framing(const ScenePrimitives& s) {
  Frame f;
  for (const auto& g : s.segments) {
    f.position_m.push_back(g.a_m);
    f.position_m.push_back(g.b_m);
  }
  for (const auto& d : s.spheres) f.position_m.push_back(d.centre_m);
  for (const auto& t : s.triangles)
    for (const Vec3* p : {&t.a_m, &t.b_m, &t.c_m}) f.position_m.push_back(*p);
  for (const auto& a : s.arrows) {
    f.position_m.push_back(a.tail_m);
    f.position_m.push_back(a.tip_m);
  }
  f.floor_enabled = s.floor_enabled;
  f.floor_height_m = s.floor_height_m;
  return f;
}

void draw_overlay(cairo_t* cr, const ScenePrimitives& s, const RenderOptions& o) {
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, 13.0);
  const Rgb text{0.88, 0.90, 0.93}, dim{0.62, 0.65, 0.70};
  double y = 20;
  if (!s.title.empty()) {
    set_rgb(cr, text);
    cairo_move_to(cr, 10, y);
    cairo_show_text(cr, s.title.c_str());
    y += 17;
  }
  cairo_set_font_size(cr, 11.5);
  for (const auto& line : s.notes) {
    set_rgb(cr, dim);
    cairo_move_to(cr, 10, y);
    cairo_show_text(cr, line.c_str());
    y += 15;
  }
  double ly = o.height - 12.0 - 15.0 * static_cast<double>(s.legend.size() - 1);
  for (const auto& [colour, name] : s.legend) {
    set_rgb(cr, colour);
    cairo_rectangle(cr, 10, ly - 9, 14, 9);
    cairo_fill(cr);
    set_rgb(cr, dim);
    cairo_move_to(cr, 30, ly);
    cairo_show_text(cr, name.c_str());
    ly += 15;
  }
}

struct Item {
  double depth;
  int kind;  // 0 segment, 1 sphere, 2 triangle
  std::size_t index;
};

}  // namespace

Image render_scene(const ScenePrimitives& s, const RenderOptions& options) {
  // The background and floor as kudaku_render draws them, then the primitives over it.
  RenderOptions base = options;
  base.overlay = false;
  base.draw_masses = false;
  const Frame frame = framing(s);
  Image image = render(frame, base);
  const View view = make_view(frame, base);

  SurfacePtr surface(cairo_image_surface_create_for_data(
      image.data.data(), CAIRO_FORMAT_ARGB32, image.width, image.height, image.stride));
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error("render_scene: cairo surface");
  ContextPtr ctx(cairo_create(surface.get()));
  cairo_t* cr = ctx.get();

  std::vector<Item> items;
  items.reserve(s.segments.size() + s.spheres.size());
  for (std::size_t i = 0; i < s.segments.size(); ++i) {
    const auto& g = s.segments[i];
    if (!finite(g.a_m) || !finite(g.b_m)) continue;
    items.push_back({0.5 * (view.project(g.a_m).depth + view.project(g.b_m).depth), 0, i});
  }
  for (std::size_t i = 0; i < s.spheres.size(); ++i)
    if (finite(s.spheres[i].centre_m))
      items.push_back({view.project(s.spheres[i].centre_m).depth, 1, i});
  for (std::size_t i = 0; i < s.triangles.size(); ++i) {
    const auto& t = s.triangles[i];
    if (!finite(t.a_m) || !finite(t.b_m) || !finite(t.c_m)) continue;
    const View::Pixel a = view.project(t.a_m), b = view.project(t.b_m), c = view.project(t.c_m);
    if ((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x) >= 0) continue;  // back face
    items.push_back({(a.depth + b.depth + c.depth) / 3.0, 2, i});
  }
  std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
    return a.depth != b.depth ? a.depth < b.depth
                              : a.kind != b.kind ? a.kind < b.kind : a.index < b.index;
  });
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_width(cr, options.line_width_px);
  for (const Item& it : items) {
    if (it.kind == 2) {  // flat-shaded as kudaku_render's solids, no seams between triangles
      const auto& t = s.triangles[it.index];
      const double light = cairo_draw::face_light(t.a_m, t.b_m, t.c_m, view.toward_eye);
      cairo_draw::fill_flat_triangle(cr, t.colour, light, view.project(t.a_m), view.project(t.b_m),
                                     view.project(t.c_m), options.line_width_px);
      continue;
    }
    if (it.kind == 0) {
      const auto& g = s.segments[it.index];
      const View::Pixel a = view.project(g.a_m), b = view.project(g.b_m);
      set_rgb(cr, g.colour);
      cairo_move_to(cr, a.x, a.y);
      cairo_line_to(cr, b.x, b.y);
      cairo_stroke(cr);
    } else {
      const auto& d = s.spheres[it.index];
      const View::Pixel c = view.project(d.centre_m);
      const View::Pixel e = view.project(d.centre_m + view.right * (0.5 * d.diameter_m));
      const double r = std::max(std::hypot(e.x - c.x, e.y - c.y), 0.8);
      set_rgb(cr, d.colour);
      cairo_arc(cr, c.x, c.y, r, 0, 2 * std::numbers::pi);
      cairo_fill(cr);
    }
  }
  // Arrows on top: a shaft and a filled head.
  for (const auto& a : s.arrows) {
    if (!finite(a.tail_m) || !finite(a.tip_m)) continue;
    const Vec3 along = a.tip_m - a.tail_m;
    const double length = along.norm();
    if (!(length > 0)) continue;
    const Vec3 neck = a.tip_m - along * (std::min(a.head_length_m, length) / length);
    const View::Pixel t = view.project(a.tail_m), n = view.project(neck), p = view.project(a.tip_m);
    set_rgb(cr, a.colour);
    cairo_set_line_width(cr, 3.0);
    cairo_move_to(cr, t.x, t.y);
    cairo_line_to(cr, n.x, n.y);
    cairo_stroke(cr);
    const double dx = p.x - n.x, dy = p.y - n.y, len = std::hypot(dx, dy);
    const double w = std::max(4.0, 0.45 * len);
    const double ux = len > 0 ? -dy / len : 0, uy = len > 0 ? dx / len : 0;
    cairo_move_to(cr, p.x, p.y);
    cairo_line_to(cr, n.x + ux * w, n.y + uy * w);
    cairo_line_to(cr, n.x - ux * w, n.y - uy * w);
    cairo_close_path(cr);
    cairo_fill(cr);
  }
  if (options.overlay) draw_overlay(cr, s, options);
  cairo_surface_flush(surface.get());
  if (cairo_status(cr) != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(std::string("render_scene: cairo: ") +
                             cairo_status_to_string(cairo_status(cr)));
  return image;
}

void write_scene_png(const ScenePrimitives& s, const RenderOptions& options,
                     const std::string& path) {
  Image image = render_scene(s, options);
  SurfacePtr surface(cairo_image_surface_create_for_data(
      image.data.data(), CAIRO_FORMAT_ARGB32, image.width, image.height, image.stride));
  if (cairo_surface_write_to_png(surface.get(), path.c_str()) != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error("cannot write " + path);
}

}  // namespace kudaku::render
