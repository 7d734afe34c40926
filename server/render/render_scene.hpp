// Coloured 3-D primitives (line segments, spheres, arrows: what a Foxglove SceneUpdate holds)
// drawn headless with kudaku_render's camera, background and floor, so that pictures of the
// derived scene channels come from the messages themselves (docs/foxglove.md, "Pictures").
// Primitives keep their own colours; they are drawn farthest first, arrows last (on top, as
// kudaku-view draws the tool force).
#pragma once

#include "render/render.hpp"

#include <string>
#include <vector>

namespace kudaku::render {

struct ScenePrimitives {
  struct Segment {
    Vec3 a_m, b_m;
    Rgb colour;
  };
  struct Sphere {
    Vec3 centre_m;
    Rgb colour;
    double diameter_m;
  };
  struct Arrow {
    Vec3 tail_m, tip_m;  ///< the tip is the end of the head
    Rgb colour;
    double head_length_m;
  };
  /// A triangle of a triangle list, counter-clockwise from its front; its colour is the mean of
  /// its vertices' (flat-shaded with kudaku_render's solid light, back faces left out).
  struct Tri {
    Vec3 a_m, b_m, c_m;
    Rgb colour;
  };
  std::vector<Segment> segments;
  std::vector<Tri> triangles;
  std::vector<Sphere> spheres;
  std::vector<Arrow> arrows;
  bool floor_enabled = false;
  double floor_height_m = 0.0;
  std::string title;              ///< first line of the overlay
  std::vector<std::string> notes; ///< further overlay lines
  /// Colour swatches with their names, bottom left (e.g. elastic, yielded, tool force).
  std::vector<std::pair<Rgb, std::string>> legend;
};

/// Draws the primitives (options.overlay: title, notes and legend; options.line_width_px for
/// segments). Throws std::runtime_error when cairo fails or the size is not positive.
Image render_scene(const ScenePrimitives& scene, const RenderOptions& options);
void write_scene_png(const ScenePrimitives& scene, const RenderOptions& options,
                     const std::string& path);

}  // namespace kudaku::render
