// The command-line options of the derived scene channels that kudaku-record and kudaku-bridge
// share (docs/foxglove.md): how foxglove/bodies draws the bodies, whether it draws the masses,
// and the length of the tool force arrow.
#pragma once

#include "foxglove/scene_builder.hpp"

namespace CLI {
class App;
}

namespace kudaku::foxglove {

/// Adds --scene-bodies (solid, wire, both), --no-scene-masses and --force-scale to `app`, each
/// setting its field of `options` as it is parsed (the defaults are SceneOptions').
void add_scene_draw_options(CLI::App& app, SceneOptions& options);

}  // namespace kudaku::foxglove
