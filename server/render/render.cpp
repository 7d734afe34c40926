#include "render/render.hpp"

#include "render/cairo_draw.hpp"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>


namespace kudaku::render {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

bool finite(const Vec3& p) { return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()); }

using cairo_draw::ContextPtr;
using cairo_draw::set_rgb;
using cairo_draw::SurfacePtr;

Rgb mix(const Rgb& a, const Rgb& b, double t) {
  return {a.r + (b.r - a.r) * t, a.g + (b.g - a.g) * t, a.b + (b.b - a.b) * t};
}

// A "nice" grid step (1, 2 or 5 times a power of ten) near `approx`.
double nice_step(double approx) {
  if (!(approx > 0)) return 1.0;
  const double p = std::pow(10.0, std::floor(std::log10(approx)));
  const double m = approx / p;
  return (m < 1.5 ? 1.0 : m < 3.5 ? 2.0 : m < 7.5 ? 5.0 : 10.0) * p;
}

// The floor square drawn under the bodies: centre and half size in x and y, and the grid step.
struct FloorRect {
  double x0, x1, y0, y1, step;
};

FloorRect floor_rect(const Frame& f) {
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  for (const Vec3& p : f.position_m) {
    if (!finite(p)) continue;
    xmin = std::min(xmin, p.x());
    xmax = std::max(xmax, p.x());
    ymin = std::min(ymin, p.y());
    ymax = std::max(ymax, p.y());
  }
  if (!(xmin <= xmax)) xmin = xmax = ymin = ymax = 0.0;
  const double cx = 0.5 * (xmin + xmax), cy = 0.5 * (ymin + ymax);
  const double half = std::max({0.5 * (xmax - xmin), 0.5 * (ymax - ymin), 0.01}) * 1.6;
  const double step = nice_step(half / 4.0);
  return {std::floor((cx - half) / step) * step, std::ceil((cx + half) / step) * step,
          std::floor((cy - half) / step) * step, std::ceil((cy + half) / step) * step, step};
}

void check_frame(const Frame& f) {
  if (f.spring_b.size() != f.spring_a.size())
    throw std::invalid_argument("render: spring_a and spring_b differ in length");
  if (!f.spring_state.empty() && f.spring_state.size() != f.spring_a.size())
    throw std::invalid_argument("render: spring_state must be empty or one per spring");
  if (!f.body_of_mass.empty() && f.body_of_mass.size() != f.position_m.size())
    throw std::invalid_argument("render: body_of_mass must be empty or one per mass");
  for (const Triangle& t : f.triangles)
    for (const Index m : t.mass)
      if (m >= f.position_m.size())
        throw std::invalid_argument("render: a triangle names mass " + std::to_string(m) +
                                    " of " + std::to_string(f.position_m.size()));
}

// Every point the automatic framing must show: the masses and, with a floor, their footprints
// on it (so the floor under a falling body stays in view).
template <typename Fn>
void for_each_framed_point(const Frame& f, const RenderOptions& o, Fn&& fn) {
  const bool floor = f.floor_enabled && o.draw_floor;
  for (const Vec3& p : f.position_m) {
    if (!finite(p)) continue;
    fn(p);
    if (floor) fn(Vec3(p.x(), p.y(), f.floor_height_m));
  }
}

struct Primitive {
  double depth;
  std::uint8_t kind;  // 0 spring, 1 mass, 2 triangle
  Index index;
};

void draw_text(cairo_t* cr, double x, double y, const std::string& s, const Rgb& c) {
  set_rgb(cr, c);
  cairo_move_to(cr, x, y);
  cairo_show_text(cr, s.c_str());
}

void draw_overlay(cairo_t* cr, const Frame& f, const RenderOptions& o) {
  cairo_select_font_face(cr, "DejaVu Sans Mono", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  const double size = std::clamp(o.height / 45.0, 9.0, 16.0);
  cairo_set_font_size(cr, size);
  const Rgb text{0.88, 0.89, 0.91}, dim{0.60, 0.62, 0.66};
  const double line = size * 1.35;
  double y = 6 + size;
  char buf[160];
  if (!f.title.empty()) {
    draw_text(cr, 8, y, f.title, text);
    y += line;
  }
  std::snprintf(buf, sizeof buf, "tick %llu   t = %.3f s", static_cast<unsigned long long>(f.tick),
                f.time_s);
  draw_text(cr, 8, y, buf, dim);
  y += line;
  const std::size_t bodies = std::max(f.body_name.size(), f.body_class.size());
  const std::size_t shown = std::min<std::size_t>(bodies, 8);
  for (std::size_t b = 0; b < shown; ++b) {
    std::string s = b < f.body_name.size() ? f.body_name[b] : "body " + std::to_string(b);
    if (b < f.body_is_tool.size() && f.body_is_tool[b]) s += " (tool)";
    if (b < f.body_class.size() && !f.body_class[b].empty()) s += ": " + f.body_class[b];
    draw_text(cr, 8, y, s, text);
    y += line;
  }
  if (bodies > shown) draw_text(cr, 8, y, "... " + std::to_string(bodies - shown) + " more", dim);

  // Legend, bottom left.
  double ly = o.height - 8.0;
  const double sw = 2.0 * size;
  auto entry = [&](const Rgb& c, const char* label, bool line_sample) {
    if (line_sample) {
      set_rgb(cr, c);
      cairo_set_line_width(cr, 2.5);
      cairo_move_to(cr, 8, ly - size * 0.35);
      cairo_line_to(cr, 8 + sw, ly - size * 0.35);
      cairo_stroke(cr);
    }
    draw_text(cr, 8 + sw + 6, ly, label, line_sample ? text : dim);
    ly -= line;
  };
  if (o.style != Style::kWire && !f.triangles.empty()) {
    entry(kYieldedColour, "yielded (tint)", true);
    entry(kCrackColour, "crack faces", true);
    entry(kSurfaceColour, "surface", true);
    if (o.style == Style::kSolid) return;
  }
  entry(dim, "broken: not drawn", false);
  entry(kYieldedColour, "yielded", true);
  entry(kElasticColour, "elastic", true);
}

void draw(cairo_t* cr, const Frame& f, const RenderOptions& o) {
  const View view = make_view(f, o);
  cairo_set_antialias(cr, CAIRO_ANTIALIAS_DEFAULT);
  set_rgb(cr, kBackground);
  cairo_paint(cr);

  // The floor: a tinted square with a grid, under everything.
  if (f.floor_enabled && o.draw_floor && !f.position_m.empty()) {
    const FloorRect r = floor_rect(f);
    const double h = f.floor_height_m;
    auto px = [&](double x, double y) { return view.project(Vec3(x, y, h)); };
    const View::Pixel c[4] = {px(r.x0, r.y0), px(r.x1, r.y0), px(r.x1, r.y1), px(r.x0, r.y1)};
    cairo_move_to(cr, c[0].x, c[0].y);
    for (int i = 1; i < 4; ++i) cairo_line_to(cr, c[i].x, c[i].y);
    cairo_close_path(cr);
    set_rgb(cr, kFloorColour);
    cairo_fill(cr);
    set_rgb(cr, kGridColour);
    cairo_set_line_width(cr, 1.0);
    const int nx = static_cast<int>(std::lround((r.x1 - r.x0) / r.step));
    const int ny = static_cast<int>(std::lround((r.y1 - r.y0) / r.step));
    for (int i = 0; i <= nx; ++i) {
      const double x = r.x0 + i * r.step;
      const View::Pixel a = px(x, r.y0), b = px(x, r.y1);
      cairo_move_to(cr, a.x, a.y);
      cairo_line_to(cr, b.x, b.y);
    }
    for (int j = 0; j <= ny; ++j) {
      const double y = r.y0 + j * r.step;
      const View::Pixel a = px(r.x0, y), b = px(r.x1, y);
      cairo_move_to(cr, a.x, a.y);
      cairo_line_to(cr, b.x, b.y);
    }
    cairo_stroke(cr);
  }

  // Springs and masses, farthest first.
  const std::size_t n = f.position_m.size();
  std::vector<View::Pixel> pix(n);
  std::vector<std::uint8_t> ok(n);
  for (std::size_t i = 0; i < n; ++i) {
    ok[i] = finite(f.position_m[i]);
    if (ok[i]) pix[i] = view.project(f.position_m[i]);
  }
  std::vector<Primitive> prims;
  prims.reserve(f.spring_a.size() + n + f.triangles.size());
  const bool solid = o.style != Style::kWire && !f.triangles.empty();
  const bool both = o.style == Style::kBoth;
  // Per mass: whether its body is drawn solid (it has triangles; a body with none keeps its wire
  // frame), and whether it still has a spring (a single mass a break left is drawn as a point).
  std::vector<std::uint8_t> on_solid(n, 0), attached(n, 0);
  if (solid) {
    const auto body = [&](Index m) { return f.body_of_mass.empty() ? Index{0} : f.body_of_mass[m]; };
    std::vector<std::uint8_t> solid_body;
    for (const Triangle& t : f.triangles) {
      const Index b = body(t.mass[0]);
      if (b >= solid_body.size()) solid_body.resize(b + 1, 0);
      solid_body[b] = 1;
    }
    for (std::size_t i = 0; i < n; ++i) {
      const Index b = body(static_cast<Index>(i));
      on_solid[i] = b < solid_body.size() ? solid_body[b] : 0;
    }
    for (std::size_t s = 0; s < f.spring_a.size(); ++s)
      if ((f.spring_state.empty() || f.spring_state[s] != kBroken) && f.spring_a[s] < n &&
          f.spring_b[s] < n)
        attached[f.spring_a[s]] = attached[f.spring_b[s]] = 1;
  }
  // Solids: the front faces (counter-clockwise from outside, so clockwise on the y-down image),
  // each at its centroid's depth; at each mass whether a spring at it yielded (the tint).
  std::vector<std::uint8_t> yielded;
  if (solid) {
    yielded.assign(n, 0);
    for (std::size_t s = 0; s < f.spring_a.size() && !f.spring_state.empty(); ++s)
      if (f.spring_state[s] == kYielded && f.spring_a[s] < n && f.spring_b[s] < n)
        yielded[f.spring_a[s]] = yielded[f.spring_b[s]] = 1;
    for (std::size_t t = 0; t < f.triangles.size(); ++t) {
      const Index* m = f.triangles[t].mass;
      if (!ok[m[0]] || !ok[m[1]] || !ok[m[2]]) continue;
      const View::Pixel &a = pix[m[0]], &b = pix[m[1]], &c = pix[m[2]];
      const double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
      if (area >= 0) continue;  // a back face (or edge-on)
      prims.push_back({(a.depth + b.depth + c.depth) / 3.0, 2, static_cast<Index>(t)});
    }
  }
  for (std::size_t s = 0; s < f.spring_a.size(); ++s) {
    const std::uint8_t st = f.spring_state.empty() ? std::uint8_t{kElastic} : f.spring_state[s];
    if (st == kBroken) continue;
    const Index a = f.spring_a[s], b = f.spring_b[s];
    if (a >= n || b >= n || !ok[a] || !ok[b]) continue;
    if (on_solid[a] && !both) continue;
    prims.push_back({0.5 * (pix[a].depth + pix[b].depth), 0, static_cast<Index>(s)});
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!ok[i]) continue;
    // On a solid only a mass without springs (debris), in kSolid; every mass in kBoth.
    const bool draw = on_solid[i] ? (both ? o.draw_masses : !attached[i]) : o.draw_masses;
    if (draw) prims.push_back({pix[i].depth, 1, static_cast<Index>(i)});
  }
  std::sort(prims.begin(), prims.end(), [](const Primitive& x, const Primitive& y) {
    if (x.depth != y.depth) return x.depth < y.depth;
    if (x.kind != y.kind) return x.kind < y.kind;
    return x.index < y.index;
  });
  double dmin = 0, dmax = 0;
  if (!prims.empty()) {
    dmin = prims.front().depth;
    dmax = prims.back().depth;
  }
  auto cue = [&](const Rgb& c, double depth) {
    if (!o.depth_cue || !(dmax > dmin)) return c;
    const double t = (depth - dmin) / (dmax - dmin);  // 0 far, 1 near
    return mix(kBackground, c, 0.6 + 0.4 * t);
  };
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_width(cr, o.line_width_px);
  for (const Primitive& p : prims) {
    if (p.kind == 2) {
      // Flat-shaded: the light of kudaku-view (a key light from above one side, a head light
      // from the eye, ambient) from the triangle's normal at the deformed positions.
      const Triangle& t = f.triangles[p.index];
      const double light = cairo_draw::face_light(f.position_m[t.mass[0]], f.position_m[t.mass[1]],
                                                  f.position_m[t.mass[2]], view.toward_eye);
      const Index body = f.body_of_mass.empty() ? 0 : f.body_of_mass[t.mass[0]];
      const bool tool = body < f.body_is_tool.size() && f.body_is_tool[body];
      Rgb c = tool ? kToolSurfaceColour : t.crack ? kCrackColour : kSurfaceColour;
      int tinted = 0;
      for (const Index m : t.mass) tinted += yielded[m];
      if (!tool && tinted > 0) c = mix(c, kYieldedColour, kYieldedTint * tinted / 3.0);
      cairo_draw::fill_flat_triangle(cr, c, light, pix[t.mass[0]], pix[t.mass[1]], pix[t.mass[2]], o.line_width_px);
      continue;
    }
    if (p.kind == 0) {
      const Index a = f.spring_a[p.index], b = f.spring_b[p.index];
      const std::uint8_t st = f.spring_state.empty() ? std::uint8_t{kElastic} : f.spring_state[p.index];
      const Index body = f.body_of_mass.empty() ? 0 : f.body_of_mass[a];
      const bool tool = body < f.body_is_tool.size() && f.body_is_tool[body];
      const Rgb c = st == kYielded ? kYieldedColour : tool ? kToolColour : kElasticColour;
      set_rgb(cr, cue(c, p.depth));
      cairo_move_to(cr, pix[a].x, pix[a].y);
      cairo_line_to(cr, pix[b].x, pix[b].y);
      cairo_stroke(cr);
    } else {
      set_rgb(cr, cue(kMassColour, p.depth));
      cairo_arc(cr, pix[p.index].x, pix[p.index].y, o.mass_radius_px, 0, 2 * std::numbers::pi);
      cairo_fill(cr);
    }
  }

  if (o.overlay) draw_overlay(cr, f, o);
}

SurfacePtr render_surface(const Frame& f, const RenderOptions& o) {
  check_frame(f);
  if (o.width <= 0 || o.height <= 0 || o.width > 16384 || o.height > 16384)
    throw std::runtime_error("render: image size must be 1..16384 pixels each way");
  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, o.width, o.height));
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(std::string("render: cairo surface: ") +
                             cairo_status_to_string(cairo_surface_status(surface.get())));
  {
    ContextPtr cr(cairo_create(surface.get()));
    draw(cr.get(), f, o);
    if (cairo_status(cr.get()) != CAIRO_STATUS_SUCCESS)
      throw std::runtime_error(std::string("render: cairo: ") +
                               cairo_status_to_string(cairo_status(cr.get())));
  }
  cairo_surface_flush(surface.get());
  return surface;
}

cairo_status_t append_bytes(void* closure, const unsigned char* data, unsigned int length) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(closure);
  out->insert(out->end(), data, data + length);
  return CAIRO_STATUS_SUCCESS;
}

}  // namespace

View::Pixel View::project(const Vec3& p) const {
  const Vec3 d = p - target;
  const double x = d.dot(right), y = d.dot(up), depth = d.dot(toward_eye);
  double s = scale_px_per_m;
  if (perspective) {
    const double dist = std::max(eye_distance_m - depth, 1e-9);
    s *= eye_distance_m / dist;
  }
  return {cx + s * x, cy - s * y, depth};
}

View make_view(const Frame& f, const RenderOptions& o) {
  const Camera& cam = o.camera;
  const double az = cam.azimuth_deg * kDegToRad, el = cam.elevation_deg * kDegToRad;
  View v;
  v.toward_eye = Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  // Right is horizontal; at the poles (elevation +-90) fall back to a fixed horizontal axis.
  Vec3 right = Vec3::UnitZ().cross(v.toward_eye);
  if (right.norm() < 1e-9) right = Vec3(-std::sin(az), std::cos(az), 0.0);
  v.right = right.normalized();
  v.up = v.toward_eye.cross(v.right).normalized();
  v.cx = 0.5 * o.width;
  v.cy = 0.5 * o.height;
  v.perspective = cam.perspective;
  const double aspect = o.height > 0 ? static_cast<double>(o.width) / o.height : 1.0;

  double half_height = cam.extent_m;
  if (cam.auto_frame) {
    // Bounds in the view plane about the origin, then centre on them.
    double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for_each_framed_point(f, o, [&](const Vec3& p) {
      xmin = std::min(xmin, p.dot(v.right));
      xmax = std::max(xmax, p.dot(v.right));
      ymin = std::min(ymin, p.dot(v.up));
      ymax = std::max(ymax, p.dot(v.up));
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    });
    if (xmin <= xmax) {
      const Vec3 c = 0.5 * (lo + hi);
      // Keep the target's depth at the bounds' centre, its screen position at the 2-D centre.
      v.target = c + v.right * (0.5 * (xmin + xmax) - c.dot(v.right)) +
                 v.up * (0.5 * (ymin + ymax) - c.dot(v.up));
      half_height = std::max({0.5 * (ymax - ymin), 0.5 * (xmax - xmin) / aspect, 1e-3});
      // Room for the overlay text at the edges.
      half_height *= o.overlay ? 1.3 : 1.1;
      if (cam.perspective) half_height = std::max(half_height, 0.5 * (hi - lo).norm() * 1.05);
    }
  } else {
    v.target = cam.look_at_m;
  }
  half_height /= std::max(cam.zoom, 1e-6);
  v.scale_px_per_m = 0.5 * o.height / std::max(half_height, 1e-9);
  if (cam.perspective) {
    v.eye_distance_m = std::max(cam.distance, 1.5) * half_height;
    // Points on the target plane keep the orthographic scale; nearer ones grow.
  }
  return v;
}

std::uint32_t Image::rgb(int x, int y) const {
  if (x < 0 || y < 0 || x >= width || y >= height) return 0;
  std::uint32_t word;
  std::memcpy(&word, data.data() + static_cast<std::size_t>(y) * stride + 4 * static_cast<std::size_t>(x),
              4);
  return word & 0xFFFFFFu;  // opaque image: premultiplied = straight
}

Image render(const Frame& frame, const RenderOptions& options) {
  SurfacePtr s = render_surface(frame, options);
  Image img;
  img.width = cairo_image_surface_get_width(s.get());
  img.height = cairo_image_surface_get_height(s.get());
  img.stride = cairo_image_surface_get_stride(s.get());
  const unsigned char* d = cairo_image_surface_get_data(s.get());
  img.data.assign(d, d + static_cast<std::size_t>(img.stride) * img.height);
  return img;
}

std::vector<std::uint8_t> render_png(const Frame& frame, const RenderOptions& options) {
  SurfacePtr s = render_surface(frame, options);
  std::vector<std::uint8_t> bytes;
  const cairo_status_t st = cairo_surface_write_to_png_stream(s.get(), append_bytes, &bytes);
  if (st != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(std::string("render: PNG: ") + cairo_status_to_string(st));
  return bytes;
}

void write_png(const Frame& frame, const RenderOptions& options, const std::string& path) {
  const std::vector<std::uint8_t> bytes = render_png(frame, options);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw std::runtime_error("render: cannot write " + path);
}

}  // namespace kudaku::render
