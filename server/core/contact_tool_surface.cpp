// The tool's surface contact (docs/model.md, "Tool contact against surfaces"): a tool carved from a
// capsule or a sphere touches every other body's surface triangles (core/surface.cpp) with that
// analytic shape. On the calling thread, after the tool contact springs of tool.cpp.
//
// The capsule is carried rigidly by the tool's handle masses, where the reaction acts: each
// substep the rigid motion x = c + R (x0 - c0) that fits them best (Kabsch) moves its axis. Against each
// surface triangle near it, the penetration is integrated over the triangle by a fixed rule
// (kSubdivisions^2 points, the centroids of the triangle's regular subdivision, each with the
// share of the triangle's rest area): a pressure p = k_p depth + c_p (rate of depth), compression
// only, depth the reach minus the distance to the capsule's axis, pushes each point in along the
// face's normal; its force goes to the triangle's three masses by the point's barycentric weights,
// and the opposite force to the tool's handle (below). The rule
// does not depend on where the tool is over the triangles, so a flat face feels flat, the load
// spreads over every triangle the capsule touches, and the force is continuous as the tool moves
// from a triangle to the next or over an edge between faces. The pressure stiffness is
// contact.tool_stiffness over the area a mass of a flat close-packed layer carries
// (sqrt(3)/2 L^2), so a flat layer pressed uniformly by d feels tool_stiffness d per mass.
//
// Broad phase: each substep looks only at the triangles gathered near each capsule (below), which
// hold every triangle it can reach; the sums run over them in the surface list's order, so the
// result is bit for bit that of a scan of the whole list (WorldOptions::tool_broad_phase = false).
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <Eigen/SVD>

#include "core/phases.hpp"

namespace kudaku::core {

namespace {

constexpr int kSubdivisions = 4;
constexpr int kPoints = kSubdivisions * kSubdivisions;

struct Rule {
  std::array<std::array<double, 3>, kPoints> b{};  // barycentric weights of each point
};

constexpr Rule make_rule() {
  Rule r;
  int q = 0;
  constexpr double m = kSubdivisions;
  for (int i = 0; i < kSubdivisions; ++i) {
    for (int j = 0; i + j < kSubdivisions; ++j) {
      const double u = (i + 1.0 / 3.0) / m, v = (j + 1.0 / 3.0) / m;
      r.b[static_cast<std::size_t>(q++)] = {1.0 - u - v, u, v};
      if (i + j + 1 < kSubdivisions) {
        const double u2 = (i + 2.0 / 3.0) / m, v2 = (j + 2.0 / 3.0) / m;
        r.b[static_cast<std::size_t>(q++)] = {1.0 - u2 - v2, u2, v2};
      }
    }
  }
  return r;
}

constexpr Rule kRule = make_rule();

// ---- Broad phase --------------------------------------------------------------------------------
// A gather lists, per tool, the surface triangles of the bodies it touches whose box meets the
// capsule's box grown by its reach plus the skin (kSkinRatio of the reach), in the list's order,
// and notes where the capsule's ends and those bodies' surface masses were. A triangle the capsule
// reaches now has its box within the reach of the capsule's box; if since the gather neither end
// has moved more than kSkinMoveShare of the skin, nor any of its masses, the two boxes were then
// within the reach plus twice that, less than the skin: it was gathered. So the lists are kept
// while that holds and the surface list is unchanged (a break exposes faces), and gathered anew
// otherwise (a scan of the list, no heap call). The share is below one half so that rounding at a
// box's edge cannot lose a triangle.
constexpr double kSkinRatio = 0.5;
constexpr double kSkinMoveShare = 0.45;

bool touchable(const Model& m, const SurfaceTriangle& tri) {
  return m.tool_of_body[m.body_of_mass[tri.mass[0]]] < 0;  // tools do not touch each other
}

// Whether every tool's list still holds every triangle its capsule can reach.
bool candidates_hold(const Model& m, const Scratch& w, const Vec3* x) {
  if (!w.tool_cand_valid || w.surface_changed) return false;
  double lim = std::numeric_limits<double>::infinity();
  for (std::size_t t = 0; t < m.tools.size(); ++t) {
    const Scratch::ToolCapsule& cap = w.tool_capsule[t];
    if (!cap.ok) continue;
    const double lt = kSkinMoveShare * kSkinRatio * cap.reach;
    // An end moved too far, or a tool that had no frame at the gather (its ends are NaN).
    if (!((cap.p0 - w.tool_cand_ends[2 * t]).squaredNorm() < lt * lt)) return false;
    if (!((cap.p1 - w.tool_cand_ends[2 * t + 1]).squaredNorm() < lt * lt)) return false;
    lim = std::min(lim, lt);
  }
  if (lim == std::numeric_limits<double>::infinity()) return true;  // no capsule this substep
  const double lim2 = lim * lim;
  const Index* id = w.tool_cand_mass.data();
  const Vec3* at = w.tool_cand_mass_at.data();
  for (std::size_t j = 0; j < w.tool_cand_mass_count; ++j) {
    if (!((x[id[j]] - at[j]).squaredNorm() < lim2)) return false;
  }
  return true;
}

// every: list every triangle of the bodies the tool touches (the scan the broad phase must equal).
void gather_candidates(const Model& m, Scratch& w, const Vec3* x, bool every) {
  std::size_t nm = 0;
  for (std::size_t k = 0; k < w.surface_count; ++k) {
    const SurfaceTriangle& tri = w.surface_tri[k];
    if (!touchable(m, tri)) continue;
    for (const Index i : tri.mass) {
      if (w.tool_cand_mark[i]) continue;
      w.tool_cand_mark[i] = 1;
      w.tool_cand_mass[nm] = i;
      w.tool_cand_mass_at[nm] = x[i];
      ++nm;
    }
  }
  for (std::size_t j = 0; j < nm; ++j) w.tool_cand_mark[w.tool_cand_mass[j]] = 0;
  w.tool_cand_mass_count = nm;
  const std::size_t nf = static_cast<std::size_t>(m.face_count());
  for (std::size_t t = 0; t < m.tools.size(); ++t) {
    const Scratch::ToolCapsule& cap = w.tool_capsule[t];
    std::size_t count = 0;
    if (cap.ok) {
      const double grow = cap.reach * (1.0 + kSkinRatio);
      const Vec3 lo = cap.p0.cwiseMin(cap.p1) - Vec3::Constant(grow);
      const Vec3 hi = cap.p0.cwiseMax(cap.p1) + Vec3::Constant(grow);
      Index* out = w.tool_cand.data() + t * nf;
      for (std::size_t k = 0; k < w.surface_count; ++k) {
        const SurfaceTriangle& tri = w.surface_tri[k];
        if (!touchable(m, tri)) continue;
        const Vec3& x0 = x[tri.mass[0]];
        const Vec3& x1 = x[tri.mass[1]];
        const Vec3& x2 = x[tri.mass[2]];
        const Vec3 tlo = x0.cwiseMin(x1).cwiseMin(x2), thi = x0.cwiseMax(x1).cwiseMax(x2);
        if (!every && ((tlo.array() > hi.array()).any() || (thi.array() < lo.array()).any())) continue;
        out[count++] = static_cast<Index>(k);
      }
      w.tool_cand_ends[2 * t] = cap.p0;
      w.tool_cand_ends[2 * t + 1] = cap.p1;
    } else {
      // No frame (or no surface): nothing listed, and a frame found later gathers anew.
      w.tool_cand_ends[2 * t] = w.tool_cand_ends[2 * t + 1] = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
    }
    w.tool_cand_count[t] = count;
  }
  w.tool_cand_valid = true;
  w.surface_changed = false;
}

// The capsule's pose: the rigid motion that fits the fit masses best (Kabsch), where the reaction
// acts (the handle). A pose sensed where the force does not act (the affine fit of all the tool's
// masses, as before) feeds the lattice's own vibration back through the contact.
Scratch::ToolCapsule capsule_pose(const Model& m, const Model::Tool& tool, const Vec3* x, const Vec3* v) {
  Scratch::ToolCapsule cap;
  const std::size_t n = tool.fit_mass.size();
  Vec3 cen = Vec3::Zero(), vcen = Vec3::Zero();
  for (const Index i : tool.fit_mass) {
    cen += x[i];
    vcen += v[i];
  }
  cen /= static_cast<double>(n);
  vcen /= static_cast<double>(n);
  Mat3 Hc = Mat3::Zero(), J = Mat3::Zero();
  Vec3 L = Vec3::Zero();
  for (std::size_t j = 0; j < n; ++j) {
    const Index i = tool.fit_mass[j];
    const Vec3 r = x[i] - cen;
    Hc.noalias() += r * tool.fit_offset[j].transpose();
    L += r.cross(v[i] - vcen);
    J += r.squaredNorm() * Mat3::Identity() - r * r.transpose();
  }
  const Eigen::JacobiSVD<Mat3> svd(Hc, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vec3 sv = svd.singularValues();
  // A tool crushed onto a line: no frame to carry the capsule.
  if (!(sv(1) > 1e-6 * sv(0)) || !(std::abs(J.determinant()) > 0.0)) return cap;
  Mat3 U = svd.matrixU();
  if ((U * svd.matrixV().transpose()).determinant() < 0.0) U.col(2) = -U.col(2);
  const Mat3 Rf = U * svd.matrixV().transpose();
  cap.omega = J.inverse() * L;  // the fit masses' angular velocity (least squares)
  cap.cen = cen;
  cap.vcen = vcen;
  cap.p0 = cen + Rf * (tool.rest_p0 - tool.rest_centroid);
  cap.p1 = cen + Rf * (tool.rest_p1 - tool.rest_centroid);
  cap.reach = tool.radius_m + m.tool_contact_thickness_m;
  cap.ok = true;
  return cap;
}

// ---- Friction (docs/model.md, "Friction") -----------------------------------------------------
// One stick anchor per tool and body: a point on the body's surface (a face and barycentric
// weights on its three masses, so it moves and deforms with the body) and a point on the tool
// (an offset from the handle's centroid, so it moves with the handle, where the force goes: a
// point carried by the fitted motion moves the other way when a sideways push on the handle tips
// the tool, and the spring measured there pumped a growing whirl), joined by a tangential spring-damper
// (Model::friction_k, friction_c). While its force is inside the cone mu N it sticks; beyond it,
// the force is put back on the cone (the direction of the trial force) and both points move: the
// tool's to the contact point, the body's so that the spring alone carries that force. The limit
// is mu_d + (mu_s - mu_d) w times N: the static share w falls with the slip (to 0 over
// Model::friction_slip_m) and heals while stuck (to 1 over Model::friction_heal_s), so the fall
// from the static to the dynamic force takes a slip, not a substep (no force step).

struct FrictionFrame {
  Vec3 cen;       // the fitted motion's centre (the couple is summed about it, as the normal force's)
  Vec3 ch, vch;   // the handle's centroid and its velocity: where the force goes
};

// The face among the body's touched triangles whose plane holds `p` best (the largest smallest
// barycentric weight of p's projection, the first on ties); its weights on Model::face_mass.
bool anchor_on_surface(const Model& m, const Scratch& w, const Vec3* x, Index body, const Vec3& p,
                       std::uint64_t& face, Vec3& bary) {
  const Index first = w.friction_first[body], count = w.friction_count[body];
  double best = -std::numeric_limits<double>::infinity();
  for (Index j = first; j < first + count; ++j) {
    const Index f = w.surface_tri[w.friction_touched[j]].face;
    const std::array<Index, 3>& fm = m.face_mass[f];
    const Vec3 e0 = x[fm[1]] - x[fm[0]], e1 = x[fm[2]] - x[fm[0]], d = p - x[fm[0]];
    const double d00 = e0.dot(e0), d01 = e0.dot(e1), d11 = e1.dot(e1), d20 = d.dot(e0), d21 = d.dot(e1);
    const double den = d00 * d11 - d01 * d01;
    if (!(den > 0.0)) continue;
    const double b1 = (d11 * d20 - d01 * d21) / den, b2 = (d00 * d21 - d01 * d20) / den;
    const double b0 = 1.0 - b1 - b2;
    const double score = std::min({b0, b1, b2});
    if (score > best) {
      best = score;
      face = f;
      bary = Vec3(b0, b1, b2);
    }
  }
  return best > -std::numeric_limits<double>::infinity();
}

// The friction of tool t against every body, after its normal contact: the tangential forces on
// the bodies' anchored masses, their opposite into force_sum and H (as the normal force's), and
// the anchors' new state.
void tool_friction(StepContext& c, std::size_t t, const FrictionFrame& fr, Vec3& force_sum, Mat3& H) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  State& st = c.state;
  const Vec3* x = st.position_m.data();
  const Vec3* v = st.velocity_m_per_s.data();
  const std::size_t nb = m.bodies.size();
  const double h = m.dt_s / static_cast<double>(m.substeps);
  for (std::size_t b = 0; b < nb; ++b) {
    const std::size_t a = t * nb + b;
    const double mus = m.friction_static[a], mud = m.friction_dynamic[a];
    if (!(mus > 0.0 || mud > 0.0)) continue;
    const double N = w.friction_normal[b].norm();
    if (!(N > 0.0) || !(w.friction_weight[b] > 0.0)) {  // no contact: released, static again
      st.friction_face[a] = kNoAnchor;
      st.friction_static_share[a] = 1.0;
      continue;
    }
    const Vec3 n = w.friction_normal[b] / N;  // out of the body, onto the tool
    const Vec3 yc = w.friction_moment[b] / w.friction_weight[b];  // the contact point
    const Index body = static_cast<Index>(b);
    if (st.friction_face[a] == kNoAnchor) {
      // First touch: both points at the contact point, no stretch, fully static.
      std::uint64_t face = 0;
      Vec3 bary;
      if (!anchor_on_surface(m, w, x, body, yc, face, bary)) continue;
      st.friction_face[a] = face;
      st.friction_body_point[a] = bary;
      st.friction_tool_point[a] = yc - fr.ch;
      st.friction_static_share[a] = 1.0;
      continue;
    }
    const std::array<Index, 3>& fm = m.face_mass[st.friction_face[a]];
    const Vec3 bw = st.friction_body_point[a];
    const Vec3 pa = bw[0] * x[fm[0]] + bw[1] * x[fm[1]] + bw[2] * x[fm[2]];
    const Vec3 va = bw[0] * v[fm[0]] + bw[1] * v[fm[1]] + bw[2] * v[fm[2]];
    const Vec3 q = fr.ch + st.friction_tool_point[a];
    const Vec3& vq = fr.vch;
    Vec3 s = q - pa;
    s -= n * n.dot(s);
    Vec3 u = vq - va;
    u -= n * n.dot(u);
    Vec3 f = -m.friction_k * s - m.friction_c * u;  // on the tool
    double share = st.friction_static_share[a];
    const double limit = (mud + (mus - mud) * share) * N;
    const double fl = f.norm();
    if (fl <= limit) {
      share = std::min(1.0, share + h / m.friction_heal_s);
      if (w.face_surface_side[st.friction_face[a]] == 0) {
        // The anchored face left the surface (a break): the same stretch, on a face still there.
        std::uint64_t face = 0;
        Vec3 bary;
        if (anchor_on_surface(m, w, x, body, q - s, face, bary)) {
          st.friction_face[a] = face;
          st.friction_body_point[a] = bary;
        }
      }
    } else {
      // Slip: the force back on the cone; the tool's point to the contact point, the body's where
      // the spring alone gives that force.
      f *= limit / fl;
      const Vec3 target = yc + f / m.friction_k;
      std::uint64_t face = 0;
      Vec3 bary;
      if (anchor_on_surface(m, w, x, body, target, face, bary)) {
        const std::array<Index, 3>& gm = m.face_mass[face];
        const Vec3 pn = bary[0] * x[gm[0]] + bary[1] * x[gm[1]] + bary[2] * x[gm[2]];
        share = std::max(0.0, share - (pn - pa).norm() / m.friction_slip_m[b]);
        st.friction_face[a] = face;
        st.friction_body_point[a] = bary;
        st.friction_tool_point[a] = yc - fr.ch;
      }
    }
    st.friction_static_share[a] = share;
    w.ext_force[fm[0]] -= bw[0] * f;
    w.ext_force[fm[1]] -= bw[1] * f;
    w.ext_force[fm[2]] -= bw[2] * f;
    force_sum += f;
    // The pair acts at one point, the body's anchor on its surface (where the friction is), so
    // the couple the hand is told is all the angular momentum it changes.
    H.noalias() += f * (pa - fr.cen).transpose();
  }
}

}  // namespace

void tool_surface_contact(StepContext& c) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  const State& st = c.state;
  if (w.tool_capsule.empty()) return;  // no tool with a surface
  const bool friction = m.friction_anchor_count() > 0;
  const Vec3* x = st.position_m.data();
  const Vec3* v = st.velocity_m_per_s.data();
  for (std::size_t t = 0; t < m.tools.size(); ++t) {
    w.tool_capsule[t] = m.tools[t].surface ? capsule_pose(m, m.tools[t], x, v) : Scratch::ToolCapsule{};
  }
  if (!w.tool_broad_phase || !candidates_hold(m, w, x)) {
    gather_candidates(m, w, x, !w.tool_broad_phase);
    ++c.profile.tool_contact_gathers;
  }
  const std::size_t nf = static_cast<std::size_t>(m.face_count());
  for (std::size_t t = 0; t < m.tools.size(); ++t) {
    const Model::Tool& tool = m.tools[t];
    const Scratch::ToolCapsule& cap = w.tool_capsule[t];
    if (!cap.ok) continue;
    const Vec3& cen = cap.cen;
    const Vec3& vcen = cap.vcen;
    const Vec3& omega = cap.omega;
    const Vec3& p0 = cap.p0;
    const Vec3& p1 = cap.p1;
    const Vec3 d = p1 - p0;
    const double dd = d.squaredNorm();
    const double reach = cap.reach;
    const double reach2 = reach * reach;
    const Vec3 lo = p0.cwiseMin(p1) - Vec3::Constant(reach), hi = p0.cwiseMax(p1) + Vec3::Constant(reach);

    Vec3 force_sum = Vec3::Zero();
    Mat3 H = Mat3::Zero();  // sum of f (y - cen)^T over the points, force on the tool
    Index touching = 0;
    Index friction_touched = 0;
    if (friction) {
      std::fill(w.friction_normal.begin(), w.friction_normal.end(), Vec3::Zero());
      std::fill(w.friction_moment.begin(), w.friction_moment.end(), Vec3::Zero());
      std::fill(w.friction_weight.begin(), w.friction_weight.end(), 0.0);
      std::fill(w.friction_count.begin(), w.friction_count.end(), 0);
    }
    const Index* cand = w.tool_cand.data() + t * nf;
    const std::size_t ncand = w.tool_cand_count[t];
    c.profile.tool_contact_candidates += static_cast<Index>(ncand);
    for (std::size_t j = 0; j < ncand; ++j) {
      const std::size_t k = cand[j];
      const SurfaceTriangle& tri = w.surface_tri[k];
      const Index b = m.body_of_mass[tri.mass[0]];
      const Vec3& x0 = x[tri.mass[0]];
      const Vec3& x1 = x[tri.mass[1]];
      const Vec3& x2 = x[tri.mass[2]];
      const Vec3 tlo = x0.cwiseMin(x1).cwiseMin(x2), thi = x0.cwiseMax(x1).cwiseMax(x2);
      if ((tlo.array() > hi.array()).any() || (thi.array() < lo.array()).any()) continue;
      // No point of the triangle within reach when its centroid is farther from the axis than the
      // reach plus the centroid's distance to its farthest corner (with a margin for rounding, so
      // that what is skipped would have given nothing).
      {
        const Vec3 g = (x0 + x1 + x2) / 3.0;
        const double rt2 = std::max({(x0 - g).squaredNorm(), (x1 - g).squaredNorm(), (x2 - g).squaredNorm()});
        const double sg = dd > 0.0 ? std::clamp((g - p0).dot(d) / dd, 0.0, 1.0) : 0.0;
        const double far = reach + std::sqrt(rt2) + 1e-9;
        if ((g - (p0 + sg * d)).squaredNorm() > far * far) continue;
      }
      const double kp = m.tool_contact_k / (2.0 * m.body_face_area_m2[b]);
      const double cp = m.tool_contact_c / (2.0 * m.body_face_area_m2[b]);
      const double wq = m.body_face_area_m2[b] / kPoints;
      const Vec3& v0 = v[tri.mass[0]];
      const Vec3& v1 = v[tri.mass[1]];
      const Vec3& v2 = v[tri.mass[2]];
      // The face's outward normal: the pressure pushes the face straight in (a push along the
      // capsule's radius would spread a soft face's masses apart around the tool until it passes).
      Vec3 face_n = (x1 - x0).cross(x2 - x0);
      const double fn = face_n.norm();
      if (!(fn > 0.0)) continue;
      face_n /= fn;
      Vec3 f0 = Vec3::Zero(), f1 = Vec3::Zero(), f2 = Vec3::Zero();
      Vec3 moment = Vec3::Zero();  // friction: sum of p w y, and of p w
      double weight = 0.0;
      bool touched = false;
      for (int q = 0; q < kPoints; ++q) {
        const std::array<double, 3>& bw = kRule.b[static_cast<std::size_t>(q)];
        const Vec3 y = bw[0] * x0 + bw[1] * x1 + bw[2] * x2;
        const double s = dd > 0.0 ? std::clamp((y - p0).dot(d) / dd, 0.0, 1.0) : 0.0;
        const Vec3 r = y - (p0 + s * d);
        const double r2 = r.squaredNorm();
        if (!(r2 < reach2)) continue;
        const double dist = std::sqrt(r2);
        if (dist < kMinSpringLength) continue;
        const Vec3 nrm = r / dist;
        const Vec3 vy = bw[0] * v0 + bw[1] * v1 + bw[2] * v2;
        const Vec3 vt = vcen + omega.cross(y - cen);
        const double rate = -nrm.dot(vy - vt);
        const double p = kp * (reach - dist) + cp * rate;
        if (!(p > 0.0)) continue;
        const Vec3 f = -(p * wq) * face_n;  // on the body at y
        f0 += bw[0] * f;
        f1 += bw[1] * f;
        f2 += bw[2] * f;
        force_sum -= f;
        H.noalias() -= f * (y - cen).transpose();
        moment += (p * wq) * y;
        weight += p * wq;
        touched = true;
      }
      if (!touched) continue;
      w.ext_force[tri.mass[0]] += f0;
      w.ext_force[tri.mass[1]] += f1;
      w.ext_force[tri.mass[2]] += f2;
      ++touching;
      if (friction) {
        if (w.friction_count[b] == 0) w.friction_first[b] = friction_touched;
        ++w.friction_count[b];
        w.friction_touched[friction_touched++] = static_cast<Index>(k);
        w.friction_normal[b] -= f0 + f1 + f2;
        w.friction_moment[b] += moment;
        w.friction_weight[b] += weight;
      }
    }
    if (friction) {
      Vec3 fch = Vec3::Zero(), fvch = Vec3::Zero();
      for (const Index i : tool.handle) {
        fch += x[i];
        fvch += v[i];
      }
      fch /= static_cast<double>(tool.handle.size());
      fvch /= static_cast<double>(tool.handle.size());
      tool_friction(c, t, FrictionFrame{cen, fch, fvch}, force_sum, H);
    }
    if (touching == 0) continue;
    // The reaction goes to the tool's handle masses, F / n_h each, where the coupling holds the
    // tool: the contact's force and the coupling's act at the same place, and the contact's couple
    // about the handle's centroid, sum (y - c_h) x f, is taken by the hand that holds the tool's
    // orientation and rendered with the coupling's torque (World::tool_wrench). Carried through
    // the tool's other masses instead (by the fitted motion's weights), force and couple would tip
    // the tool over: only the coupling's angular stiffness (sum k_i |r_i|^2, about 0.01 N m/rad for
    // the demo's stylus) holds it upright, and pressed on a frictionless face it buckles sideways
    // at a few tenths of a newton (measured: the force fell from 1.1 N at 7 mm without a break).
    Vec3 ch = Vec3::Zero();
    for (const Index i : tool.handle) ch += x[i];
    ch /= static_cast<double>(tool.handle.size());
    const Vec3 arm = cen - ch;  // H is about cen: the couple about c_h adds arm x F
    const Vec3 couple = Vec3(H(2, 1) - H(1, 2), H(0, 2) - H(2, 0), H(1, 0) - H(0, 1)) + arm.cross(force_sum);
    const Vec3 share = force_sum / static_cast<double>(tool.handle.size());
    for (const Index i : tool.handle) w.ext_force[i] += share;
    // The hand holds the tool against the couple (-couple on the tool), so the device feels
    // +couple (the coupling's reactions are summed with the same convention).
    w.wrench_torque_sum[t] += couple;
    w.wrench[t].contacts += touching;
    c.profile.tool_contacts += touching;
    c.profile.tool_surface_contacts += touching;
    w.ext_used = true;
  }
}

}  // namespace kudaku::core
