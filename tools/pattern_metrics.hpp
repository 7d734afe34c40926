// Measurements of the collision patterns (a)-(d) (docs/reproduction.md), shared by the
// kudaku-patterns tool and tests/reproduction. Plain functions over a core::World.
#pragma once

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "core/world.hpp"

namespace kudaku::repro {

using core::Index;
using core::Mat3;
using core::Vec3;

/// A world and its initial positions (for rigid fits against the start).
struct Run {
  explicit Run(const core::SceneDesc& scene) : world(scene), initial(world.state().position_m) {}
  void advance_to(double t_s) {
    const auto target = static_cast<std::uint64_t>(std::llround(t_s / world.model().dt_s));
    while (world.state().tick < target) world.step();
  }
  Index body(const std::string& name) const {
    const auto& n = world.model().body_names;
    return static_cast<Index>(std::find(n.begin(), n.end(), name) - n.begin());
  }
  core::World world;
  std::vector<Vec3> initial;
};

/// Masses of the body's largest fragment (connected component).
inline std::vector<Index> largest_fragment(const core::World& w, Index body) {
  const core::BodyInfo& b = w.model().bodies[body];
  std::map<Index, Index> count;
  for (Index i = b.first_mass; i < b.first_mass + b.mass_count; ++i) ++count[w.fragment_of_mass()[i]];
  Index root = 0, best = 0;
  for (const auto& [r, c] : count) {
    if (c > best) best = c, root = r;
  }
  std::vector<Index> out;
  for (Index i = b.first_mass; i < b.first_mass + b.mass_count; ++i) {
    if (w.fragment_of_mass()[i] == root) out.push_back(i);
  }
  return out;
}

/// Best rigid motion (Kabsch) taking the initial positions of `masses` to their current ones:
/// its rotation angle, and the RMS distance left after it (how much the shape changed).
struct RigidFit {
  Mat3 rotation = Mat3::Identity();
  double angle_deg = 0;
  double rms_residual_m = 0;
};
inline RigidFit fit_rigid(const Run& run, const std::vector<Index>& masses) {
  const auto& p = run.world.state().position_m;
  Vec3 c0 = Vec3::Zero(), c1 = Vec3::Zero();
  for (Index i : masses) c0 += run.initial[i], c1 += p[i];
  c0 /= double(masses.size());
  c1 /= double(masses.size());
  Mat3 h = Mat3::Zero();
  for (Index i : masses) h += (run.initial[i] - c0) * (p[i] - c1).transpose();
  Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 d = Mat3::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
  RigidFit f;
  f.rotation = svd.matrixV() * d * svd.matrixU().transpose();
  f.angle_deg = std::acos(std::clamp((f.rotation.trace() - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / M_PI;
  double s = 0;
  for (Index i : masses) s += (f.rotation * (run.initial[i] - c0) - (p[i] - c1)).squaredNorm();
  f.rms_residual_m = std::sqrt(s / double(masses.size()));
  return f;
}

/// Axis-aligned bounds of a set of masses.
inline std::pair<Vec3, Vec3> bounds(const core::World& w, const std::vector<Index>& masses) {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (Index i : masses) lo = lo.cwiseMin(w.state().position_m[i]), hi = hi.cwiseMax(w.state().position_m[i]);
  return {lo, hi};
}

// Pattern (a): A1's centre against A2's far (+x) boundary, and A2's masses knocked out ahead of A1.
struct PatternA {
  double a1_center_x_m, a2_far_x_m, a2_center_x_m;
  Index a2_detached_ahead;  ///< A2 masses outside A2's largest fragment, ahead of A1's centre
  double a2_broken_fraction;
  std::string a1_class, a2_class;
};
inline PatternA measure_a(const Run& r) {
  const Index a1 = r.body("A1"), a2 = r.body("A2");
  const auto s1 = r.world.body_stats(a1), s2 = r.world.body_stats(a2);
  const auto main = largest_fragment(r.world, a2);
  PatternA m{};
  m.a1_center_x_m = s1.center_of_mass_m.x();
  m.a2_far_x_m = bounds(r.world, main).second.x();
  m.a2_center_x_m = s2.center_of_mass_m.x();
  std::vector<char> in_main(r.world.model().mass_count(), 0);
  for (Index i : main) in_main[i] = 1;
  const auto& b = r.world.model().bodies[a2];
  for (Index i = b.first_mass; i < b.first_mass + b.mass_count; ++i) {
    if (!in_main[i] && r.world.state().position_m[i].x() > m.a1_center_x_m) ++m.a2_detached_ahead;
  }
  m.a2_broken_fraction = s2.broken_fraction;
  m.a1_class = std::string(core::outcome_name(s1.outcome));
  m.a2_class = std::string(core::outcome_name(s2.outcome));
  return m;
}

// Pattern (b): both bodies' breaks and classes, and B1 knocked away (its velocity along -x).
struct PatternB {
  double b1_broken, b2_broken, b1_largest_share, b2_largest_share, b1_velocity_x, b2_shape_rms_m;
  Index b1_fragments, b2_fragments;
  std::string b1_class, b2_class;
};
inline PatternB measure_b(const Run& r) {
  const Index b1 = r.body("B1"), b2 = r.body("B2");
  const auto s1 = r.world.body_stats(b1), s2 = r.world.body_stats(b2);
  return {s1.broken_fraction, s2.broken_fraction, s1.largest_fragment_share,
          s2.largest_fragment_share, s1.velocity_m_per_s.x(),
          fit_rigid(r, largest_fragment(r.world, b2)).rms_residual_m, s1.fragments, s2.fragments,
          std::string(core::outcome_name(s1.outcome)), std::string(core::outcome_name(s2.outcome))};
}

// Pattern (c): C2's tilt (rotation of its largest fragment), the lift of its bottom corner farthest
// from the impact, the floor clearance of its lowest mass, and where its springs broke.
struct PatternC {
  double c2_tilt_deg, far_corner_lift_m, near_corner_lift_m, c2_min_z_m, c1_broken, c2_broken;
  std::string c1_class, c2_class;
};
inline PatternC measure_c(const Run& r) {
  const Index c1 = r.body("C1"), c2 = r.body("C2");
  const auto s1 = r.world.body_stats(c1), s2 = r.world.body_stats(c2);
  const auto& b = r.world.model().bodies[c2];
  // The impact point: C1's initial centre projected on the floor plane.
  Vec3 hit = Vec3::Zero();
  const auto& bc1 = r.world.model().bodies[c1];
  for (Index i = bc1.first_mass; i < bc1.first_mass + bc1.mass_count; ++i) hit += r.initial[i];
  hit /= double(bc1.mass_count);
  double zmin = std::numeric_limits<double>::infinity();
  for (Index i = b.first_mass; i < b.first_mass + b.mass_count; ++i) zmin = std::min(zmin, r.initial[i].z());
  Index far = b.first_mass, near = b.first_mass;
  double dfar = -1, dnear = std::numeric_limits<double>::infinity();
  for (Index i = b.first_mass; i < b.first_mass + b.mass_count; ++i) {
    if (r.initial[i].z() > zmin + 1e-6) continue;
    const double d = std::hypot(r.initial[i].x() - hit.x(), r.initial[i].y() - hit.y());
    if (d > dfar) dfar = d, far = i;
    if (d < dnear) dnear = d, near = i;
  }
  PatternC m{};
  m.c2_tilt_deg = fit_rigid(r, largest_fragment(r.world, c2)).angle_deg;
  m.far_corner_lift_m = r.world.state().position_m[far].z() - r.initial[far].z();
  m.near_corner_lift_m = r.world.state().position_m[near].z() - r.initial[near].z();
  m.c2_min_z_m = s2.bounds_min_m.z();
  m.c1_broken = s1.broken_fraction;
  m.c2_broken = s2.broken_fraction;
  m.c1_class = std::string(core::outcome_name(s1.outcome));
  m.c2_class = std::string(core::outcome_name(s2.outcome));
  return m;
}

// Pattern (d): D1's class, D2's class, rotation and how well its largest fragment kept its shape.
struct PatternD {
  double d1_broken, d1_largest_share, d2_broken, d2_largest_share, d2_rotation_deg, d2_shape_rms_m;
  std::string d1_class, d2_class;
};
inline PatternD measure_d(const Run& r) {
  const Index d1 = r.body("D1"), d2 = r.body("D2");
  const auto s1 = r.world.body_stats(d1), s2 = r.world.body_stats(d2);
  const RigidFit f = fit_rigid(r, largest_fragment(r.world, d2));
  return {s1.broken_fraction, s1.largest_fragment_share, s2.broken_fraction,
          s2.largest_fragment_share, f.angle_deg, f.rms_residual_m,
          std::string(core::outcome_name(s1.outcome)), std::string(core::outcome_name(s2.outcome))};
}

}  // namespace kudaku::repro
