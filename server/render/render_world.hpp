// Frames of the physics core's World for kudaku_render (the offline runner's path). Kept apart
// from render.hpp so that DDS clients draw without linking the core.
#pragma once

#include "core/world.hpp"
#include "render/render.hpp"

namespace kudaku::render {

/// The frame of a model and state: springs not connected are broken, springs whose yield ratio
/// rose above its initial value are yielded; tools, floor, names from the model.
Frame frame_from_world(const core::Model& model, const core::State& state);
/// The same, with each body's outcome class (World::body_stats) and the tick time.
Frame frame_from_world(const core::World& world);

}  // namespace kudaku::render
