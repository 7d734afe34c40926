// Pictures of a recording's derived scene channels (docs/foxglove.md, "Pictures"): the
// foxglove/bodies and foxglove/tools SceneUpdates of an MCAP file, replayed up to a moment as a
// Foxglove 3D panel would hold them (each entity replaced by the next with its id, deletions
// applied), turned into kudaku_render's coloured primitives. Nothing is taken from the native
// topics: what is drawn is what the messages say, in their colours.
#pragma once

#include "foxglove/messages.hpp"
#include "render/render_scene.hpp"

#include <cstdint>
#include <map>
#include <string>

namespace kudaku::foxglove {

/// The entities shown at one moment, per topic and id.
struct SceneAt {
  std::map<std::string, SceneEntity> bodies, tools;
  double at_s = 0;          ///< the moment, seconds after the file's first message
  std::uint64_t updates = 0;  ///< SceneUpdate messages applied
};

/// Reads `path` and applies every foxglove/bodies and foxglove/tools message logged up to
/// `at_s` seconds after the first message (negative: all of them). Throws std::runtime_error
/// for a file that cannot be read or a message that does not decode (with its topic and
/// sequence).
SceneAt scene_at(const std::string& path, double at_s);

/// The primitives of the entities (LINE_LIST/STRIP/LOOP lines as segments, spheres, arrows),
/// and an overlay naming each body's state and each tool's force from their metadata.
render::ScenePrimitives primitives(const SceneAt& scene);

}  // namespace kudaku::foxglove
