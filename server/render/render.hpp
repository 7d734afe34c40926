// kudaku_render: draws lattice bodies into a cairo image (PNG), headless and deterministic.
//
// The drawing follows MODEL.md, "Drawing": elastic springs cyan/blue-green, yielded springs red,
// broken springs not drawn. Masses are small dots, the floor a tinted plane with a grid, and a
// small overlay names the scene, the tick and time, and each body (with its outcome class when
// given). Springs and masses are drawn in painter's order (farthest first). The same Frame and
// options give the same pixels and the same PNG bytes.
//
// The input is plain arrays (Frame), so a DDS subscriber can fill it from BodyTopology/BodyState
// without the physics core; render/render_world.hpp fills it from a World for the offline runner.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/types.hpp"

namespace kudaku::render {

using core::Index;
using core::Vec3;

/// Per-spring state as drawn: 0 elastic, 1 yielded (its yield point moved), 2 broken.
enum SpringState : std::uint8_t { kElastic = 0, kYielded = 1, kBroken = 2 };

/// One triangle of a body's surface (docs/model.md, "Body surfaces"): three masses,
/// counter-clockwise seen from outside, and whether a break exposed it (a crack face: a face
/// inside the intact body).
struct Triangle {
  Index mass[3] = {0, 0, 0};
  bool crack = false;
};

/// What render() draws of the bodies: the wire frame (springs and masses, the paper's drawing),
/// lit flat-shaded solids from Frame::triangles, or the wire frame over the solids.
enum class Style : std::uint8_t { kWire, kSolid, kBoth };

/// Everything that is drawn, as plain arrays. z is up (the floor is the plane z = floor_height_m).
struct Frame {
  std::vector<Vec3> position_m;               ///< per mass
  std::vector<Index> spring_a, spring_b;      ///< per spring: the two masses
  std::vector<std::uint8_t> spring_state;     ///< per spring: SpringState
  std::vector<Index> body_of_mass;            ///< per mass (may be empty: all in body 0)
  std::vector<std::uint8_t> body_is_tool;     ///< per body: 1 for a tool (drawn grey when elastic)
  std::vector<std::string> body_name;         ///< per body, for the overlay (may be empty)
  std::vector<std::string> body_class;        ///< per body: outcome class, for the overlay (optional)
  std::vector<Triangle> triangles;            ///< the surfaces (Style::kSolid, kBoth); may be empty
  bool floor_enabled = false;
  double floor_height_m = 0.0;
  std::string title;                          ///< e.g. the scene name
  std::uint64_t tick = 0;
  double time_s = 0.0;
};

struct Camera {
  double azimuth_deg = 35.0;    ///< about z, from +x towards +y, of the direction to the eye
  double elevation_deg = 25.0;  ///< above the xy plane
  /// >1 zooms in, <1 out, relative to the framing (automatic or extent_m).
  double zoom = 1.0;
  /// Frame all masses automatically; otherwise look at look_at_m with a view half-height extent_m.
  bool auto_frame = true;
  Vec3 look_at_m = Vec3::Zero();
  double extent_m = 0.1;
  /// Orthographic by default; a simple pinhole perspective when true, the eye at `distance`
  /// times the framed radius from the look-at point (>= 1.5).
  bool perspective = false;
  double distance = 4.0;
};

struct RenderOptions {
  int width = 800;
  int height = 600;
  Camera camera;
  double line_width_px = 1.5;
  double mass_radius_px = 1.4;
  bool draw_masses = true;
  bool draw_floor = true;
  bool overlay = true;      ///< title, tick/time, bodies, legend
  bool depth_cue = true;    ///< far lines fade slightly towards the background
  Style style = Style::kWire;
};

/// RGB colours of the drawing, 0..1, exposed so that tests and docs agree with the renderer.
struct Rgb {
  double r, g, b;
};
inline constexpr Rgb kBackground{0.08, 0.09, 0.11};
inline constexpr Rgb kElasticColour{0.0, 0.78, 0.82};   // cyan / blue-green
inline constexpr Rgb kYieldedColour{0.92, 0.12, 0.10};  // red
inline constexpr Rgb kToolColour{0.70, 0.70, 0.76};     // elastic springs of a tool body
inline constexpr Rgb kMassColour{0.85, 0.87, 0.90};
inline constexpr Rgb kFloorColour{0.20, 0.19, 0.16};
inline constexpr Rgb kGridColour{0.34, 0.32, 0.27};
// Solids (kudaku-view's colours, docs/viewer.md, "Solids"), before lighting.
inline constexpr Rgb kSurfaceColour{0.62, 0.70, 0.78};      // the outside: pale steel blue
inline constexpr Rgb kCrackColour{0.96, 0.62, 0.16};        // faces a break exposed: amber
inline constexpr Rgb kToolSurfaceColour{0.70, 0.70, 0.76};
inline constexpr double kYieldedTint = 0.55;                // share of kYieldedColour at a yielded mass

/// The projection used for one image: world point -> pixel (x right, y down) and a depth
/// (larger is nearer the eye).
struct View {
  Vec3 target = Vec3::Zero();
  Vec3 right = Vec3::UnitY(), up = Vec3::UnitZ(), toward_eye = Vec3::UnitX();
  double scale_px_per_m = 1.0;  ///< at the target plane
  double cx = 0, cy = 0;        ///< pixel of the target
  bool perspective = false;
  double eye_distance_m = 0.0;
  struct Pixel {
    double x, y, depth;
  };
  Pixel project(const Vec3& p) const;
};

/// The view render() uses for this frame and these options.
View make_view(const Frame& frame, const RenderOptions& options);

/// A rendered image: cairo ARGB32 (premultiplied, native-endian 32-bit words), `stride` bytes a row.
struct Image {
  int width = 0, height = 0, stride = 0;
  std::vector<std::uint8_t> data;
  /// The pixel at (x, y) as 0..255 RGB; (0, 0, 0) outside the image.
  std::uint32_t rgb(int x, int y) const;  ///< 0xRRGGBB
};

/// Draw the frame. Throws std::runtime_error when cairo fails or the size is not positive.
Image render(const Frame& frame, const RenderOptions& options);
/// The PNG file's bytes of render(frame, options).
std::vector<std::uint8_t> render_png(const Frame& frame, const RenderOptions& options);
/// Write render_png() to path. Throws std::runtime_error on failure.
void write_png(const Frame& frame, const RenderOptions& options, const std::string& path);

}  // namespace kudaku::render
