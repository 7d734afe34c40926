// A box to cut in two (tests/core/test_surface.cpp, tests/app/test_surface_feed.cpp,
// tests/render, tests/viewer): one free body of nx x ny x nz masses with no floor, and the springs
// that cross a horizontal plane, the cut every surface test makes.
#pragma once

#include <algorithm>
#include <vector>

#include "core/world.hpp"

namespace kudaku::test {

/// One box of nx x ny x nz masses named "box", no floor.
inline core::SceneDesc free_box(int nx, int ny, int nz) {
  core::SceneDesc s;
  s.floor.enabled = false;
  core::BodyDesc b;
  b.name = "box";
  b.shape = core::Shape::box_by_masses(nx, ny, nz);
  s.bodies.push_back(b);
  return s;
}

/// Halfway between the lowest and the highest mass, nudged up 0.1 mm so that no layer lies on it.
inline double middle_height(const std::vector<core::Vec3>& x) {
  double lo = 1e9, hi = -1e9;
  for (const core::Vec3& p : x) lo = std::min(lo, p.z()), hi = std::max(hi, p.z());
  return 0.5 * (lo + hi) + 1e-4;
}

/// Calls broken(k) for every spring k whose masses lie on either side of the plane z = zc.
template <class Broken>
void springs_across(const core::Model& m, const std::vector<core::Vec3>& x, double zc, Broken&& broken) {
  for (core::Index k = 0; k < m.spring_count(); ++k) {
    const double za = x[m.spring_a[k]].z(), zb = x[m.spring_b[k]].z();
    if ((za - zc) * (zb - zc) < 0) broken(k);
  }
}

}  // namespace kudaku::test
