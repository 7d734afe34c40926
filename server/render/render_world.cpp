#include "render/render_world.hpp"

#include <string>

namespace kudaku::render {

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
