#include "render/render_world.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace kudaku::render {

namespace {

// The surfaces of a state (docs/model.md, "Body surfaces"): the faces of the lattice's cells
// with material on one side only, where a cell is material while all its springs are connected;
// a face inside the intact lattice (a cell on both sides) is a crack face. The same list as
// World::surface, rebuilt from the state (frames are drawn from saved states too).
std::vector<Triangle> surface_of(const core::Model& m, const core::State& st) {
  std::vector<std::uint8_t> material(m.cell_count(), 0);
  for (Index c = 0; c < m.cell_count(); ++c) {
    bool all = true;
    for (Index e = m.cell_edge_offset[c]; e < m.cell_edge_offset[c + 1] && all; ++e)
      all = m.cell_edge[e] < st.spring_connected.size() && st.spring_connected[m.cell_edge[e]] != 0;
    material[c] = all ? 1 : 0;
  }
  std::vector<Triangle> out;
  for (Index f = 0; f < m.face_count(); ++f) {
    const Index c0 = m.face_cell[f][0], c1 = m.face_cell[f][1];
    const bool m0 = material[c0] != 0, m1 = c1 != core::Model::kNoCell && material[c1] != 0;
    if (m0 == m1) continue;
    const auto& t = m.face_mass[f];  // faces away from c0
    Triangle tri;
    tri.mass[0] = t[0];
    tri.mass[1] = m0 ? t[1] : t[2];
    tri.mass[2] = m0 ? t[2] : t[1];
    tri.crack = c1 != core::Model::kNoCell;
    out.push_back(tri);
  }
  return out;
}

}  // namespace

Frame frame_from_world(const core::Model& model, const core::State& state) {
  Frame f;
  f.position_m = state.position_m;
  f.spring_a = model.spring_a;
  f.spring_b = model.spring_b;
  const std::size_t ns = model.spring_a.size();
  f.spring_state.resize(ns, kElastic);
  for (std::size_t s = 0; s < ns; ++s) {
    if (s < state.spring_connected.size() && !state.spring_connected[s]) {
      f.spring_state[s] = kBroken;
    } else if (s < state.spring_yield_ratio.size() && s < model.spring_initial_yield_ratio.size() &&
               state.spring_yield_ratio[s] > model.spring_initial_yield_ratio[s]) {
      f.spring_state[s] = kYielded;
    }
  }
  f.body_of_mass = model.body_of_mass;
  f.body_name = model.body_names;
  f.body_is_tool.resize(model.bodies.size(), 0);
  for (std::size_t b = 0; b < model.bodies.size() && b < model.tool_of_body.size(); ++b)
    f.body_is_tool[b] = model.tool_of_body[b] >= 0 ? 1 : 0;
  f.floor_enabled = model.floor.enabled;
  f.floor_height_m = model.floor.height_m;
  f.triangles = surface_of(model, state);
  f.tick = state.tick;
  f.time_s = static_cast<double>(state.tick) * model.dt_s;
  return f;
}

Frame frame_from_world(const core::World& world) {
  Frame f = frame_from_world(world.model(), world.state());
  f.body_class.resize(world.model().bodies.size());
  for (Index b = 0; b < world.model().bodies.size(); ++b)
    f.body_class[b] = std::string(core::outcome_name(world.body_stats(b).outcome));
  return f;
}

}  // namespace kudaku::render
