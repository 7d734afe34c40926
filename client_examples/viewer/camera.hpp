// The orbit camera of kudaku-view: it looks at a target from an azimuth/elevation/distance,
// z up, with a perspective projection. Matrices are column-major, ready for glLoadMatrixd.
#pragma once

#include <array>

namespace kudaku::viewer {

using Mat4 = std::array<double, 16>;

struct OrbitCamera {
  std::array<double, 3> target{0, 0, 0};
  double azimuth_deg = 35;    ///< about z, from +x towards +y, of the direction to the eye
  double elevation_deg = 25;  ///< above the xy plane, clamped to (-89, 89)
  double distance_m = 0.3;
  double fovy_deg = 35;

  /// Look at the box [lo, hi] so that it fills the view.
  void frame(const std::array<double, 3>& lo, const std::array<double, 3>& hi);
  /// Mouse motion in pixels: drag left/right turns about z, up/down changes the elevation.
  void orbit(double dx_px, double dy_px);
  /// Moves the target in the view plane so that the scene follows the cursor.
  void pan(double dx_px, double dy_px, int viewport_height_px);
  /// Wheel steps: positive zooms in.
  void zoom(double steps);

  std::array<double, 3> eye() const;
  Mat4 view() const;
  Mat4 projection(double aspect) const;
};

}  // namespace kudaku::viewer
