// What render.cpp and render_scene.cpp draw alike with cairo (private to kudaku_render): owning
// pointers to cairo's surface and context, the source colour, and the flat-shaded triangle of
// the solids (the light of kudaku-view: a key light from above one side, a head light from the
// eye, ambient), filled without anti-aliasing so neighbouring triangles meet without a seam.
#pragma once

#include <cairo.h>

#include <algorithm>
#include <memory>

#include "render/render.hpp"

namespace kudaku::render::cairo_draw {

struct SurfaceDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
};
struct ContextDeleter {
  void operator()(cairo_t* c) const { cairo_destroy(c); }
};
using SurfacePtr = std::unique_ptr<cairo_surface_t, SurfaceDeleter>;
using ContextPtr = std::unique_ptr<cairo_t, ContextDeleter>;

inline void set_rgb(cairo_t* cr, const Rgb& c) { cairo_set_source_rgb(cr, c.r, c.g, c.b); }

/// The light on a face with corners a, b, c (counter-clockwise seen from outside), in [0, 1].
inline double face_light(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& toward_eye) {
  Vec3 nrm = (b - a).cross(c - a);
  if (nrm.norm() > 0) nrm.normalize();
  const Vec3 key = Vec3(0.42, 0.28, 0.86).normalized();
  return std::min(1.0, 0.28 + 0.42 * std::max(0.0, nrm.dot(key)) + 0.38 * std::max(0.0, nrm.dot(toward_eye)));
}

/// Fills the triangle of pixels a, b, c with `colour` times `light`; leaves the line width at
/// `line_width_px` and anti-aliasing at cairo's default, as the lines drawn next expect.
inline void fill_flat_triangle(cairo_t* cr, const Rgb& colour, double light, const View::Pixel& a,
                               const View::Pixel& b, const View::Pixel& c, double line_width_px) {
  set_rgb(cr, {colour.r * light, colour.g * light, colour.b * light});
  cairo_set_antialias(cr, CAIRO_ANTIALIAS_NONE);
  cairo_move_to(cr, a.x, a.y);
  cairo_line_to(cr, b.x, b.y);
  cairo_line_to(cr, c.x, c.y);
  cairo_close_path(cr);
  cairo_set_line_width(cr, 1.0);
  cairo_fill_preserve(cr);
  cairo_stroke(cr);
  cairo_set_antialias(cr, CAIRO_ANTIALIAS_DEFAULT);
  cairo_set_line_width(cr, line_width_px);
}

}  // namespace kudaku::render::cairo_draw
