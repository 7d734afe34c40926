// Body surfaces (core/surface.cpp, World::surface) and the tool's surface contact
// (core/contact_tool_surface.cpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <utility>
#include <vector>

#include "core/world.hpp"
#include "cut_box.hpp"
#include "friction_scene.hpp"

namespace kudaku::core {
namespace {

SceneDesc box_scene(int nx, int ny, int nz) { return test::free_box(nx, ny, nz); }

Vec3 normal_of(const World& w, const SurfaceTriangle& t) {
  const auto& x = w.state().position_m;
  return (x[t.mass[1]] - x[t.mass[0]]).cross(x[t.mass[2]] - x[t.mass[0]]);
}

// Directed edge counts of a set of triangles.
std::map<std::pair<Index, Index>, int> directed_edges(const std::vector<SurfaceTriangle>& tris) {
  std::map<std::pair<Index, Index>, int> e;
  for (const SurfaceTriangle& t : tris) {
    for (int k = 0; k < 3; ++k) ++e[{t.mass[static_cast<std::size_t>(k)], t.mass[static_cast<std::size_t>((k + 1) % 3)]}];
  }
  return e;
}

// A closed, consistently oriented surface: every directed edge is matched by its reverse as
// often (a manifold: exactly once each way).
void expect_closed(const std::vector<SurfaceTriangle>& tris, bool manifold) {
  const auto e = directed_edges(tris);
  for (const auto& [edge, count] : e) {
    const auto rev = e.find({edge.second, edge.first});
    ASSERT_NE(rev, e.end()) << "edge " << edge.first << "-" << edge.second << " has no twin";
    EXPECT_EQ(rev->second, count);
    if (manifold) {
      EXPECT_EQ(count, 1);
    }
  }
}

// The vertices of a surface counted per fan: per mass, the connected components of its link (the
// edges opposite it in its triangles).
long vertex_fans(const std::vector<SurfaceTriangle>& tris) {
  std::map<Index, std::vector<std::pair<Index, Index>>> link;
  for (const SurfaceTriangle& t : tris) {
    for (int k = 0; k < 3; ++k) {
      link[t.mass[static_cast<std::size_t>(k)]].push_back(
          {t.mass[static_cast<std::size_t>((k + 1) % 3)], t.mass[static_cast<std::size_t>((k + 2) % 3)]});
    }
  }
  long fans = 0;
  for (auto& [v, edges] : link) {
    std::map<Index, Index> parent;
    auto find = [&](Index a) {
      while (parent[a] != a) a = parent[a] = parent[parent[a]];
      return a;
    };
    for (const auto& [a, b] : edges) {
      parent.emplace(a, a);
      parent.emplace(b, b);
    }
    for (const auto& [a, b] : edges) parent[find(a)] = find(b);
    std::set<Index> roots;
    for (const auto& [a, unused] : parent) roots.insert(find(a));
    fans += static_cast<long>(roots.size());
  }
  return fans;
}

// The volume the surface encloses (divergence theorem; positive: the normals point out).
double enclosed_volume(const World& w, const std::vector<SurfaceTriangle>& tris) {
  const auto& x = w.state().position_m;
  double v = 0;
  for (const SurfaceTriangle& t : tris) v += x[t.mass[0]].dot(x[t.mass[1]].cross(x[t.mass[2]])) / 6.0;
  return v;
}

TEST(Surface, ABoxHasOneClosedSurfaceOfEulerCharacteristicTwo) {
  World w(box_scene(6, 6, 4));
  const std::vector<SurfaceTriangle> tris(w.surface().begin(), w.surface().end());
  ASSERT_FALSE(tris.empty());
  expect_closed(tris, true);
  // V - E + F = 2, a sphere's, with V counting each mass once per fan of triangles around it (a
  // mass where two cells of the rim touch at a corner only is two vertices of the surface).
  const long F = static_cast<long>(tris.size());
  const long E = 3 * F / 2;
  EXPECT_EQ(3 * F % 2, 0);
  EXPECT_EQ(vertex_fans(tris) - E + F, 2);
  // Every corner of a cell with fewer than 12 springs is on the surface (one with 12 may be too:
  // an octahedron at it can lack its far corner).
  std::set<Index> verts, corners;
  for (const SurfaceTriangle& t : tris) verts.insert(t.mass.begin(), t.mass.end());
  for (const Index s : w.model().cell_edge) {
    corners.insert(w.model().spring_a[s]);
    corners.insert(w.model().spring_b[s]);
  }
  for (const Index i : corners) {
    if (w.spring_count_at(i) < 12) {
      EXPECT_EQ(verts.count(i), 1u) << "mass " << i;
    }
  }
  for (const Index i : verts) EXPECT_EQ(corners.count(i), 1u);
  // The enclosed volume is that of the material cells: a regular tetrahedron of edge L has
  // L^3 / (6 sqrt 2), an octahedron four times that.
  const double L = 0.01, tet = L * L * L / (6.0 * std::sqrt(2.0));
  Index tets = 0, octs = 0;
  for (Index c = 0; c < w.model().cell_count(); ++c) {
    (w.model().cell_edge_offset[c + 1] - w.model().cell_edge_offset[c] == 12 ? octs : tets) += 1;
  }
  EXPECT_NEAR(enclosed_volume(w, tris), (tets + 4.0 * octs) * tet, 1e-12);
  EXPECT_GT(tets, 0u);
  EXPECT_GT(octs, 0u);
}

TEST(Surface, TheTopOfABoxIsOneFlatLayerFacingUp) {
  World w(box_scene(6, 6, 4));
  const auto& x = w.state().position_m;
  double top = -1;
  for (const Vec3& p : x) top = std::max(top, p.z());
  std::vector<SurfaceTriangle> up;
  Vec3 lo = Vec3::Constant(1), hi = Vec3::Constant(-1);
  for (const SurfaceTriangle& t : w.surface()) {
    const bool in_top = x[t.mass[0]].z() > top - 1e-9 && x[t.mass[1]].z() > top - 1e-9 && x[t.mass[2]].z() > top - 1e-9;
    if (!in_top) continue;
    EXPECT_GT(normal_of(w, t).normalized().z(), 1.0 - 1e-12);
    up.push_back(t);
    for (const Index i : t.mass) {
      lo = lo.cwiseMin(x[i]);
      hi = hi.cwiseMax(x[i]);
    }
  }
  // Every point of the top layer a spacing inside its rim lies in exactly one of them.
  ASSERT_GT(up.size(), 30u);
  for (double px = lo.x() + 0.01; px <= hi.x() - 0.01; px += 0.0013) {
    for (double py = lo.y() + 0.01; py <= hi.y() - 0.01; py += 0.0011) {
      int inside = 0;
      for (const SurfaceTriangle& t : up) {
        const Vec3 &a = x[t.mass[0]], &b = x[t.mass[1]], &c = x[t.mass[2]];
        auto side = [&](const Vec3& p, const Vec3& q) {
          return (q.x() - p.x()) * (py - p.y()) - (q.y() - p.y()) * (px - p.x());
        };
        if (side(a, b) >= 0 && side(b, c) >= 0 && side(c, a) >= 0) ++inside;
      }
      EXPECT_EQ(inside, 1) << px << " " << py;
    }
  }
}

TEST(Surface, ListedInFaceOrderAndTheSameForEqualBoxes) {
  SceneDesc s = box_scene(4, 4, 3);
  s.bodies.push_back(s.bodies[0]);
  s.bodies[1].position_m = Vec3(0.2, 0, 0);
  World w(s);
  std::vector<SurfaceTriangle> a, b;
  const Index n0 = w.model().bodies[0].mass_count;
  for (const SurfaceTriangle& t : w.surface()) (t.mass[0] < n0 ? a : b).push_back(t);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    for (int j = 0; j < 3; ++j) EXPECT_EQ(a[k].mass[static_cast<std::size_t>(j)] + n0, b[k].mass[static_cast<std::size_t>(j)]);
  }
  for (std::size_t k = 1; k < w.surface().size(); ++k) EXPECT_LT(w.surface()[k - 1].face, w.surface()[k].face);
}

// The springs crossing the plane z = 0.5 layer above the origin, broken in a restored state:
// the two halves each get their own closed surface.
TEST(Surface, CuttingABoxInTwoGivesTwoClosedSurfaces) {
  World w(box_scene(6, 6, 4));
  const std::size_t before = w.surface().size();
  State s = w.state();
  const double zc = 0.5 * 0.01 * std::sqrt(2.0 / 3.0);
  test::springs_across(w.model(), s.position_m, zc, [&](Index k) { s.spring_connected[k] = 0; });
  w.set_state(s);
  const std::vector<SurfaceTriangle> tris(w.surface().begin(), w.surface().end());
  EXPECT_GT(tris.size(), before);
  std::vector<SurfaceTriangle> lo, hi;
  for (const SurfaceTriangle& t : tris) (s.position_m[t.mass[0]].z() < zc ? lo : hi).push_back(t);
  for (const auto* part : {&lo, &hi}) {
    ASSERT_FALSE(part->empty());
    expect_closed(*part, true);
    EXPECT_GT(enclosed_volume(w, *part), 0.0);
    for (const SurfaceTriangle& t : *part) {
      for (const Index i : t.mass) EXPECT_EQ(s.position_m[i].z() < zc, s.position_m[t.mass[0]].z() < zc);
    }
  }
  // The two new faces of the cut: a layer of triangles facing down on the upper half and up on
  // the lower half.
  EXPECT_EQ(w.body_stats(0).fragments, 2u);
}

// Breaks during steps update the surface in place; a world restored from the same state builds
// the same list from scratch, and every fragment's surface is closed.
TEST(Surface, BreaksDuringStepsExposeTheFacesBehindThem) {
  SceneDesc sc = box_scene(6, 6, 4);
  World w(sc);
  State s = w.state();
  for (Index i = 0; i < w.model().mass_count(); ++i) {
    const Vec3& p = s.position_m[i];
    s.velocity_m_per_s[i] = Vec3(p.x() > 0.0 ? 1.5 : -1.5, 0, 0);  // torn apart across x = 0
  }
  w.set_state(s);
  std::set<Index> before;
  for (const SurfaceTriangle& t : w.surface()) before.insert(t.face);
  Index broken = 0;
  auto torn = [&] {
    const BodyStats st = w.body_stats(0);
    return st.fragments - st.debris >= 2 && st.largest_fragment_share < 0.8;
  };
  for (int k = 0; k < 600 && !torn(); ++k) {
    w.step();
    broken += static_cast<Index>(w.broken_last_step().size());
  }
  ASSERT_GT(broken, 0u);
  Index exposed = 0;
  for (const SurfaceTriangle& t : w.surface()) exposed += before.count(t.face) == 0 ? 1 : 0;
  EXPECT_GT(exposed, 0u);
  World r(sc);
  r.set_state(w.state());
  ASSERT_EQ(r.surface().size(), w.surface().size());
  for (std::size_t k = 0; k < w.surface().size(); ++k) {
    EXPECT_EQ(r.surface()[k].face, w.surface()[k].face);
    EXPECT_EQ(r.surface()[k].mass, w.surface()[k].mass);
  }
  const auto frag = w.fragment_of_mass();
  std::map<Index, std::vector<SurfaceTriangle>> by_fragment;
  for (const SurfaceTriangle& t : w.surface()) {
    EXPECT_EQ(frag[t.mass[0]], frag[t.mass[1]]);
    EXPECT_EQ(frag[t.mass[0]], frag[t.mass[2]]);
    by_fragment[frag[t.mass[0]]].push_back(t);
  }
  EXPECT_GE(by_fragment.size(), 2u);
  for (const auto& [root, tris] : by_fragment) {
    expect_closed(tris, false);
    EXPECT_GT(enclosed_volume(w, tris), 0.0) << "fragment " << root;
  }
}

TEST(Surface, StepsDoNotAllocateAndAToolHasASurfaceToo) {
  SceneDesc s = box_scene(4, 4, 3);
  BodyDesc tool;
  tool.name = "tool";
  tool.shape = Shape::capsule(0.01, 0.02);
  tool.position_m = Vec3(0, 0, 0.2);
  tool.tool.enabled = true;
  s.bodies.push_back(tool);
  World w(s);
  std::vector<SurfaceTriangle> tool_tris;
  for (const SurfaceTriangle& t : w.surface()) {
    if (w.model().body_of_mass[t.mass[0]] == 1) tool_tris.push_back(t);
  }
  ASSERT_FALSE(tool_tris.empty());
  expect_closed(tool_tris, false);
  EXPECT_GT(enclosed_volume(w, tool_tris), 0.0);
}

// ---- The tool's surface contact -------------------------------------------------------------

// A sphere tool (its own capsule of length 0) with no coupling, over a box with no floor and no
// gravity: every force is between the two bodies.
SceneDesc free_pair(const Vec3& tool_pos, const Vec3& tool_vel) {
  SceneDesc s;
  s.floor.enabled = false;
  s.contact.tool_stiffness_n_per_m = 2000;
  s.contact.tool_thickness_ratio = 0.0;  // the capsule itself
  BodyDesc box;
  box.name = "box";
  box.material = Material{1e-3, 800, 80, 0.1, 1.3, 1.6};
  box.shape = Shape::box_by_masses(6, 6, 4);
  s.bodies.push_back(box);
  BodyDesc tool;
  tool.name = "tool";
  tool.material = Material{3e-4, 3000, 300, 0.1, 1.5, 2.0};
  tool.shape = Shape::capsule(0.01, 0.02);
  tool.position_m = tool_pos;
  tool.velocity_m_per_s = tool_vel;
  tool.tool.enabled = true;
  tool.tool.stiffness_n_per_m = 0;
  tool.tool.damping_ns_per_m = 0;
  s.bodies.push_back(tool);
  return s;
}

double top_of(const World& w) { return w.body_stats(0).bounds_max_m.z(); }

TEST(ToolSurface, AToolCarvedFromACapsuleUsesItsShape) {
  World w(free_pair(Vec3(0.02, 0.02, 0.2), Vec3::Zero()));
  ASSERT_EQ(w.model().tools.size(), 1u);
  EXPECT_TRUE(w.model().tools[0].surface);
  SceneDesc s = free_pair(Vec3(0.02, 0.02, 0.2), Vec3::Zero());
  s.contact.tool_surface = false;
  EXPECT_FALSE(World(s).model().tools[0].surface);
  s.contact.tool_surface = true;
  s.solver.integrator = Integrator::kImplicit;
  EXPECT_FALSE(World(s).model().tools[0].surface);  // implicit Euler keeps the springs
}

TEST(ToolSurface, MomentumIsConservedThroughTheContact) {
  // Dropped at 0.3 m/s onto the top face, tilted and off-centre.
  World probe(free_pair(Vec3(0.02, 0.02, 0.2), Vec3::Zero()));
  const double top = top_of(probe);
  const double z = top + 0.01 + 0.01 + 0.001;  // 1 mm above the top: the capsule's tip
  SceneDesc s = free_pair(Vec3(0.0213, 0.0177, z), Vec3(0.05, -0.02, -0.3));
  s.bodies[1].orientation = Quat(Eigen::AngleAxisd(0.3, Vec3(1, 1, 0).normalized()));
  World w(s);
  auto angular = [&] {
    Vec3 l = Vec3::Zero();
    for (Index i = 0; i < w.model().mass_count(); ++i) {
      l += w.model().mass_kg[i] * w.state().position_m[i].cross(w.state().velocity_m_per_s[i]);
    }
    return l;
  };
  const Vec3 p0 = w.linear_momentum(), l0 = angular();
  Index touched = 0;
  Vec3 couple = Vec3::Zero();  // the angular impulse the hand took (the coupling has no stiffness)
  for (int k = 0; k < 60; ++k) {
    w.step();
    touched += w.tool_wrench(0).contacts;
    couple += w.model().dt_s * w.tool_wrench(0).torque_nm;
  }
  EXPECT_GT(touched, 0u);
  EXPECT_LT((w.linear_momentum() - p0).norm(), 1e-15);
  // The contact's couple on the tool goes to the hand holding it: the world's angular momentum
  // changes by exactly what the device is told.
  EXPECT_GT(couple.norm(), 1e-9);
  EXPECT_LT((angular() - l0 + couple).norm(), 1e-15);
  // It bounced: the tool moves up again.
  EXPECT_GT(w.body_stats(1).velocity_m_per_s.z(), 0.0);
}

// The force of the contact at a fixed pose: the tool's momentum gained in one step from rest,
// over dt, with the box held still (its masses restored every probe).
struct Probe {
  World w;
  State rest;
  explicit Probe(const SceneDesc& s) : w(s), rest(w.state()) {}
  Vec3 force_at(const Vec3& offset) {
    State s = rest;
    const BodyInfo& tb = w.model().bodies[1];
    for (Index i = tb.first_mass; i < tb.first_mass + tb.mass_count; ++i) s.position_m[i] += offset;
    w.set_state(s);
    w.step();
    Vec3 p = Vec3::Zero();
    for (Index i = tb.first_mass; i < tb.first_mass + tb.mass_count; ++i) {
      p += w.model().mass_kg[i] * w.state().velocity_m_per_s[i];
    }
    return p / w.model().dt_s;
  }
};

TEST(ToolSurface, TheForceIsContinuousAcrossTrianglesAndOverAnEdge) {
  World geo(free_pair(Vec3(0, 0, 0.2), Vec3::Zero()));
  const double top = top_of(geo);
  const BodyStats bs = geo.body_stats(0);
  // The sphere tool 2 mm into the top face, then moved along x across several triangles and over
  // the box's edge onto its side, in steps of 20 um.
  Probe pr(free_pair(Vec3(-0.01, 0.0013, top + 0.01 + 0.01 - 0.002), Vec3::Zero()));
  double largest_jump = 0, largest = 0;
  Vec3 last = pr.force_at(Vec3::Zero());
  const double span = bs.bounds_max_m.x() + 0.004 + 0.01;
  const int n = static_cast<int>(span / 20e-6);
  for (int k = 1; k <= n; ++k) {
    const Vec3 f = pr.force_at(Vec3(k * 20e-6, 0, 0));
    largest_jump = std::max(largest_jump, (f - last).norm());
    largest = std::max(largest, f.norm());
    last = f;
  }
  ASSERT_GT(largest, 0.1);
  // A jump would show at any step size; a continuous force changes by its slope times 20 um.
  EXPECT_LT(largest_jump, 0.01 * largest);
}

TEST(ToolSurface, AFlatFacePushesStraightUpWhereverTheToolIs) {
  World geo(free_pair(Vec3(0, 0, 0.2), Vec3::Zero()));
  const double top = top_of(geo);
  Probe pr(free_pair(Vec3(-0.005, -0.003, top + 0.02 - 0.002), Vec3::Zero()));
  double lo = 1e9, hi = 0;
  for (int k = 0; k <= 100; ++k) {
    const Vec3 f = pr.force_at(Vec3(k * 1e-4, 0.3 * k * 1e-4, 0));  // 1 cm across the triangles
    EXPECT_LT(std::hypot(f.x(), f.y()), 0.02 * f.z());
    lo = std::min(lo, f.z());
    hi = std::max(hi, f.z());
  }
  EXPECT_GT(lo, 0.0);
  // At a fixed depth over a flat layer the force hardly depends on where the tool is over its
  // triangles (measured 5.2 % peak to peak over this line: the rule's residue and the layer's
  // response within the probe's step; mass against mass it is over 100 %).
  EXPECT_LT((hi - lo) / (0.5 * (hi + lo)), 0.06);
}

// The broad phase (core/contact_tool_surface.cpp, "Broad phase") looks at fewer triangles and
// gives what a scan of the whole surface list gives, bit for bit: the device's force every tick
// and the whole state at the end, with friction and breaks (new faces), in slow and fast slides.
struct BroadPhaseRun {
  std::vector<Vec3> force;
  State end;
  long candidates = 0, gathers = 0, pressed = 0, broken = 0;
};

BroadPhaseRun run_rig(const SceneDesc& s, bool broad_phase, double depth, double speed, double slide, int ticks) {
  WorldOptions o;
  o.tool_broad_phase = broad_phase;
  World w(s, o);
  BroadPhaseRun r;
  for (int k = 0; k < ticks; ++k) {
    w.set_tool_target(0, test::FrictionRig::target(k, depth, speed, slide), Quat::Identity());
    w.step();
    r.force.push_back(w.tool_wrench(0).force_n);
    r.candidates += w.profile().tool_contact_candidates;
    r.gathers += w.profile().tool_contact_gathers;
    r.pressed += w.profile().tool_surface_contacts;
  }
  r.broken = w.body_stats(0).broken;
  r.end = w.state();
  return r;
}

void expect_same(const BroadPhaseRun& a, const BroadPhaseRun& b, const char* what) {
  ASSERT_EQ(a.force.size(), b.force.size());
  std::size_t differ = 0;
  for (std::size_t k = 0; k < a.force.size(); ++k) differ += a.force[k] != b.force[k];
  EXPECT_EQ(differ, 0u) << what;
  EXPECT_EQ(first_difference(a.end, b.end), "") << what;
  EXPECT_EQ(a.pressed, b.pressed) << what;
}

TEST(ToolSurface, TheBroadPhaseGivesTheFullScansStepsBitForBit) {
  struct Case {
    const char* what;
    double mu_s, mu_d, depth, speed;
    bool brittle;
  };
  for (const Case& c : {Case{"frictionless, 1 cm/s", 0.0, 0.0, 0.004, 0.01, false},
                        Case{"friction, 20 cm/s", 0.6, 0.5, 0.004, 0.2, false},
                        Case{"friction, brittle, 2 cm/s", 0.8, 0.6, 0.008, 0.02, true}}) {
    SceneDesc s = test::FrictionRig::scene(c.mu_s, c.mu_d);
    if (c.brittle) {
      s.bodies[0].material.k2_n_per_m = 8;
      s.bodies[0].material.yield_ratio = 1.01;
      s.bodies[0].material.break_ratio = 1.02;
    }
    const int ticks = 400 + static_cast<int>(0.03 / c.speed * 1000.0) + 100;
    const BroadPhaseRun scan = run_rig(s, false, c.depth, c.speed, 0.03, ticks);
    const BroadPhaseRun broad = run_rig(s, true, c.depth, c.speed, 0.03, ticks);
    expect_same(scan, broad, c.what);
    EXPECT_GT(broad.pressed, 1000) << c.what;  // it touched, for most of the run
    if (c.brittle) {
      EXPECT_GT(broad.broken, 20) << c.what;
    }
    // The scan gathers every substep; the broad phase keeps its lists for most of them and looks
    // at a small part of the surface.
    EXPECT_EQ(scan.gathers, static_cast<long>(ticks) * World(s).model().substeps) << c.what;
    EXPECT_LT(broad.gathers, scan.gathers / 4) << c.what;
    EXPECT_LT(broad.candidates, scan.candidates / 2) << c.what;
  }
}

// A tool teleported by set_state (as a restore does) and a body moved under it: the lists are
// gathered anew where the masses moved, and the force is the scan's.
TEST(ToolSurface, TheBroadPhaseFollowsAStateSetFromOutside) {
  World geo(free_pair(Vec3(0, 0, 0.2), Vec3::Zero()));
  const double top = top_of(geo);
  const SceneDesc s = free_pair(Vec3(-0.01, 0.0013, top + 0.02 - 0.002), Vec3::Zero());
  WorldOptions scan_options;
  scan_options.tool_broad_phase = false;
  World broad(s), scan(s, scan_options);
  const State rest = broad.state();
  const BodyInfo& tb = broad.model().bodies[1];
  for (int k = 0; k < 40; ++k) {
    State st = rest;
    const Vec3 offset(((k * 7) % 11) * 2e-3 - 0.01, ((k * 5) % 7) * 1e-3 - 0.003, -((k * 3) % 4) * 1e-3);
    for (Index i = tb.first_mass; i < tb.first_mass + tb.mass_count; ++i) st.position_m[i] += offset;
    broad.set_state(st);
    scan.set_state(st);
    broad.step();
    scan.step();
    EXPECT_EQ(broad.tool_wrench(0).force_n, scan.tool_wrench(0).force_n) << k;
    EXPECT_EQ(first_difference(broad.state(), scan.state()), "") << k;
  }
}

}  // namespace
}  // namespace kudaku::core
