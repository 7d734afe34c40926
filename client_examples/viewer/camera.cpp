#include "viewer/camera.hpp"

#include <algorithm>
#include <cmath>

namespace kudaku::viewer {
namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
using V3 = std::array<double, 3>;
V3 sub(V3 a, V3 b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
V3 cross(V3 a, V3 b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(V3 a, V3 b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 unit(V3 a) {
  const double n = std::sqrt(dot(a, a));
  return n > 0 ? V3{a[0] / n, a[1] / n, a[2] / n} : a;
}

}  // namespace

void OrbitCamera::frame(const V3& lo, const V3& hi) {
  for (int i = 0; i < 3; ++i) target[i] = 0.5 * (lo[i] + hi[i]);
  const V3 d = sub(hi, lo);
  const double radius = std::max(0.5 * std::sqrt(dot(d, d)), 0.01);
  distance_m = 1.15 * radius / std::sin(0.5 * fovy_deg * kDegToRad);
}

void OrbitCamera::orbit(double dx_px, double dy_px) {
  azimuth_deg -= 0.4 * dx_px;
  azimuth_deg = std::fmod(azimuth_deg, 360.0);
  elevation_deg = std::clamp(elevation_deg + 0.4 * dy_px, -89.0, 89.0);
}

void OrbitCamera::pan(double dx_px, double dy_px, int viewport_height_px) {
  const double h = std::max(viewport_height_px, 1);
  const double m_per_px = 2.0 * distance_m * std::tan(0.5 * fovy_deg * kDegToRad) / h;
  const V3 fwd = unit(sub(target, eye()));
  const V3 right = unit(cross(fwd, V3{0, 0, 1}));
  const V3 up = cross(right, fwd);
  for (int i = 0; i < 3; ++i) target[i] += m_per_px * (-dx_px * right[i] + dy_px * up[i]);
}

void OrbitCamera::zoom(double steps) {
  distance_m = std::clamp(distance_m * std::pow(0.85, steps), 1e-4, 1e4);
}

V3 OrbitCamera::eye() const {
  const double az = azimuth_deg * kDegToRad, el = elevation_deg * kDegToRad;
  return {target[0] + distance_m * std::cos(el) * std::cos(az),
          target[1] + distance_m * std::cos(el) * std::sin(az),
          target[2] + distance_m * std::sin(el)};
}

Mat4 OrbitCamera::view() const {
  const V3 e = eye();
  const V3 f = unit(sub(target, e));
  const V3 s = unit(cross(f, V3{0, 0, 1}));
  const V3 u = cross(s, f);
  return {s[0], u[0], -f[0], 0,  s[1], u[1], -f[1], 0,  s[2], u[2], -f[2], 0,
          -dot(s, e), -dot(u, e), dot(f, e), 1};
}

Mat4 OrbitCamera::projection(double aspect) const {
  const double n = std::max(distance_m * 0.01, 1e-5), fr = distance_m * 100.0;
  const double t = 1.0 / std::tan(0.5 * fovy_deg * kDegToRad);
  return {t / aspect, 0, 0, 0,  0, t, 0, 0,  0, 0, (fr + n) / (n - fr), -1,
          0, 0, 2 * fr * n / (n - fr), 0};
}

}  // namespace kudaku::viewer
