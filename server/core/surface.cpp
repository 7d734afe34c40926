// Body surfaces (docs/model.md, "Body surfaces"): every body's boundary as triangles over its
// masses, the faces of the lattice's cells with material on one side only, kept current as
// springs break.
//
// The FCC lattice is tiled by regular tetrahedra and octahedra whose faces are the lattice's
// triangles; each triangle is a face of one tetrahedron and one octahedron. A cell is material
// while all its edges are connected springs (a tetrahedron's 6, an octahedron's 12; its 3
// diagonals are no springs). A break empties every cell the spring is an edge of (two tetrahedra
// and two octahedra inside a body), so the faces behind appear, and a fragment's cells bound it
// on every side: each fragment has its own closed surface. The topology (cells, faces, the cells
// of each spring) is compiled with the model; the material cells and the surface list are
// derived from spring_connected, rebuilt by build_surface and updated by surface_after_breaks
// without a heap call. The list is kept in face index order, so it is the same whether it was
// updated break by break or rebuilt from a restored state.
#include <algorithm>
#include <map>
#include <stdexcept>

#include "core/lattice.hpp"
#include "core/phases.hpp"

namespace kudaku::core {

void add_body_cells(Model& model, const LatticeBody& lat, Index first_mass, Index first_spring) {
  // The spring joining two local masses (lat.springs is sorted by (a, b)).
  auto spring_of = [&](Index a, Index b) {
    if (a > b) std::swap(a, b);
    const auto it = std::lower_bound(lat.springs.begin(), lat.springs.end(), LatticeSpring{a, b},
                                     [](const LatticeSpring& x, const LatticeSpring& y) {
                                       return x.a != y.a ? x.a < y.a : x.b < y.b;
                                     });
    if (it == lat.springs.end() || it->a != a || it->b != b) {
      throw std::logic_error("a lattice cell's edge is no spring");
    }
    return first_spring + static_cast<Index>(it - lat.springs.begin());
  };
  if (model.cell_edge_offset.empty()) model.cell_edge_offset.push_back(0);
  if (model.cell_face_offset.empty()) model.cell_face_offset.push_back(0);
  std::map<std::array<Index, 3>, Index> face_of;  // sorted masses -> face (this body's)
  const Vec3* x0 = model.initial_position_m.data();
  for (const LatticeCell& cell : lat.cells) {
    const Index c = model.cell_count();
    const int nv = cell.octahedron ? 6 : 4;
    Vec3 centroid = Vec3::Zero();
    for (int q = 0; q < nv; ++q) centroid += x0[first_mass + cell.v[static_cast<std::size_t>(q)]];
    centroid /= nv;
    for (int p = 0; p < nv; ++p) {
      for (int q = p + 1; q < nv; ++q) {
        if (cell.octahedron && q == p + 3) continue;  // a diagonal
        model.cell_edge.push_back(spring_of(cell.v[static_cast<std::size_t>(p)], cell.v[static_cast<std::size_t>(q)]));
      }
    }
    model.cell_edge_offset.push_back(static_cast<Index>(model.cell_edge.size()));
    std::array<std::array<Index, 3>, 8> faces{};
    int nf = 0;
    if (cell.octahedron) {
      for (int m = 0; m < 8; ++m) {
        faces[static_cast<std::size_t>(nf++)] = {cell.v[(m & 1) ? 3 : 0], cell.v[(m & 2) ? 4 : 1], cell.v[(m & 4) ? 5 : 2]};
      }
    } else {
      faces = {{{cell.v[0], cell.v[1], cell.v[2]}, {cell.v[0], cell.v[1], cell.v[3]},
                {cell.v[0], cell.v[2], cell.v[3]}, {cell.v[1], cell.v[2], cell.v[3]}}};
      nf = 4;
    }
    for (int k = 0; k < nf; ++k) {
      std::array<Index, 3> t = faces[static_cast<std::size_t>(k)];
      for (Index& i : t) i += first_mass;
      std::array<Index, 3> key = t;
      std::sort(key.begin(), key.end());
      const auto [it, fresh] = face_of.emplace(key, model.face_count());
      if (fresh) {
        // Normal away from this cell's centroid.
        const Vec3 nrm = (x0[t[1]] - x0[t[0]]).cross(x0[t[2]] - x0[t[0]]);
        if (nrm.dot(x0[t[0]] - centroid) < 0.0) std::swap(t[1], t[2]);
        model.face_mass.push_back(t);
        model.face_cell.push_back({c, Model::kNoCell});
      } else {
        model.face_cell[it->second][1] = c;
      }
      model.cell_face.push_back(it->second);
    }
    model.cell_face_offset.push_back(static_cast<Index>(model.cell_face.size()));
  }
}

void finish_surface_topology(Model& model) {
  if (model.cell_edge_offset.empty()) model.cell_edge_offset.push_back(0);
  if (model.cell_face_offset.empty()) model.cell_face_offset.push_back(0);
  const Index ns = model.spring_count();
  model.spring_cell_offset.assign(ns + 1, 0);
  for (const Index s : model.cell_edge) ++model.spring_cell_offset[s + 1];
  for (Index s = 0; s < ns; ++s) model.spring_cell_offset[s + 1] += model.spring_cell_offset[s];
  model.spring_cell.assign(model.cell_edge.size(), 0);
  std::vector<Index> fill(model.spring_cell_offset.begin(), model.spring_cell_offset.end() - 1);
  for (Index c = 0; c < model.cell_count(); ++c) {
    for (Index e = model.cell_edge_offset[c]; e < model.cell_edge_offset[c + 1]; ++e) {
      model.spring_cell[fill[model.cell_edge[e]]++] = c;
    }
  }
}

namespace {

// 0: not on the surface; 1: material on side 0 only (the stored order faces out); 2: on side 1
// only (the order reversed faces out).
std::uint8_t face_side(const Model& m, const Scratch& w, Index f) {
  const std::array<Index, 2>& c = m.face_cell[f];
  const bool m0 = w.cell_material[c[0]] != 0;
  const bool m1 = c[1] != Model::kNoCell && w.cell_material[c[1]] != 0;
  return m0 == m1 ? 0 : (m0 ? 1 : 2);
}

SurfaceTriangle oriented(const Model& m, Index f, std::uint8_t side) {
  const std::array<Index, 3>& t = m.face_mass[f];
  return side == 1 ? SurfaceTriangle{{t[0], t[1], t[2]}, f} : SurfaceTriangle{{t[0], t[2], t[1]}, f};
}

// Inserts face f into (or removes it from) the sorted surface list.
void surface_insert(const Model& m, Scratch& w, Index f, std::uint8_t side) {
  SurfaceTriangle* b = w.surface_tri.data();
  SurfaceTriangle* e = b + w.surface_count;
  SurfaceTriangle* at = std::lower_bound(b, e, f, [](const SurfaceTriangle& t, Index v) { return t.face < v; });
  std::copy_backward(at, e, e + 1);
  *at = oriented(m, f, side);
  ++w.surface_count;
}

void surface_erase(Scratch& w, Index f) {
  SurfaceTriangle* b = w.surface_tri.data();
  SurfaceTriangle* e = b + w.surface_count;
  SurfaceTriangle* at = std::lower_bound(b, e, f, [](const SurfaceTriangle& t, Index v) { return t.face < v; });
  if (at == e || at->face != f) return;
  std::copy(at + 1, e, at);
  --w.surface_count;
}

}  // namespace

void build_surface(const Model& m, const State& st, Scratch& w) {
  for (Index c = 0; c < m.cell_count(); ++c) {
    bool all = true;
    for (Index e = m.cell_edge_offset[c]; e < m.cell_edge_offset[c + 1]; ++e) {
      all = all && st.spring_connected[m.cell_edge[e]] != 0;
    }
    w.cell_material[c] = all ? 1 : 0;
  }
  w.surface_count = 0;
  for (Index f = 0; f < m.face_count(); ++f) {
    const std::uint8_t side = face_side(m, w, f);
    w.face_surface_side[f] = side;
    if (side != 0) w.surface_tri[w.surface_count++] = oriented(m, f, side);
  }
  w.surface_changed = true;
}

void surface_after_breaks(const Model& m, Scratch& w, const Index* springs, std::size_t count) {
  for (std::size_t k = 0; k < count; ++k) {
    const Index s = springs[k];
    for (Index e = m.spring_cell_offset[s]; e < m.spring_cell_offset[s + 1]; ++e) {
      const Index c = m.spring_cell[e];
      if (!w.cell_material[c]) continue;
      w.cell_material[c] = 0;
      for (Index q = m.cell_face_offset[c]; q < m.cell_face_offset[c + 1]; ++q) {
        const Index f = m.cell_face[q];
        const std::uint8_t before = w.face_surface_side[f], after = face_side(m, w, f);
        if (before == after) continue;
        w.face_surface_side[f] = after;
        w.surface_changed = true;
        if (before != 0) surface_erase(w, f);
        if (after != 0) surface_insert(m, w, f, after);
      }
    }
  }
}

}  // namespace kudaku::core
