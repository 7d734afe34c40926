// A scene as the server runs it: the loaded file (LoadedScene) and everything the tick needs to
// run it, built and allocated off the tick (PreparedScene), so a load or reset is swapped in
// between two ticks by moving one pointer (docs/architecture.md, "One tick").
#pragma once

#include "app/surface_feed.hpp"
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "config/scene_loader.hpp"
#include "config/server_config.hpp"
#include "core/world.hpp"
#include "dds/kudaku_dds.hpp"
#include "haptics/command_validator.hpp"
#include "haptics/device_profile.hpp"
#include "haptics/output_shaper.hpp"
#include "haptics/tool_session.hpp"

namespace kudaku::server {

/// A scene as the server loads it: the file, the overrides applied to it (the device profile's
/// coupling first, then the user's), and the result.
struct LoadedScene {
  std::string path;  ///< as published in SceneInfo.scene_path (a catalog name for LOAD_SCENE)
  std::string yaml;  ///< the file's text as read (published in SceneInfo)
  std::vector<std::string> overrides;
  core::SceneDesc desc;
};

/// Loads `path` with `user_overrides`, giving every tool body the profile's coupling stiffness
/// and damping (as "bodies.<name>.tool.stiffness=..." overrides, so the offline runner can
/// rebuild exactly the same scene), and pinning every mesh file to the content read (as
/// "bodies.<index>.shape...mesh.hash=..." overrides after the user's, so a re-simulation against
/// a changed mesh file says so). Throws config::ConfigError.
LoadedScene load_scene_for_device(const std::string& path,
                                  const std::vector<std::string>& user_overrides,
                                  const haptics::DeviceProfile& profile);
/// The same from text already read; `source_name` is the name in messages and SceneInfo, `files`
/// where its mesh files are read (LOAD_SCENE: beside the file, inside the scenes directory).
LoadedScene load_scene_text_for_device(std::string yaml, const std::string& source_name,
                                       const std::vector<std::string>& user_overrides,
                                       const haptics::DeviceProfile& profile,
                                       const config::SceneFiles& files = {});

/// The profile named in `device`, with its explicit overrides applied.
haptics::DeviceProfile make_profile(const config::DeviceConfig& device);

/// Everything of one tool the tick keeps: its validation, session, output shaping and what it
/// echoes in feedback.
struct ToolChannel {
  core::Index tool = 0;         ///< index into model().tools
  std::uint32_t tool_id = 0;    ///< body index = ToolCommand.tool_id
  haptics::CommandValidator validator;
  haptics::ToolSession session;
  haptics::OutputShaper shaper;
  haptics::SessionOutput out;   ///< this tick's session result (drive_tools)
  bool rejected_last = false;   ///< the owner's newest command this tick was refused
  bool foreign_last = false;    ///< another writer's command was refused since the last feedback
  std::uint64_t applied_seq = 0;
  std::int64_t applied_client_time_ns = 0;
  std::uint64_t rejected = 0;   ///< the owner's commands refused by validation
  std::uint64_t foreign = 0;    ///< other writers' commands refused in the tick
};

/// The tick's copy of the state for the publisher (BodyState), double-buffered.
struct Snapshot {
  std::uint64_t tick = 0;
  std::uint32_t generation = 0;
  std::vector<core::Vec3> positions;
  std::vector<std::uint8_t> spring_state;
  std::vector<std::uint32_t> fragments;  // per body
  std::vector<std::uint8_t> outcome;     // per body
  bool ready = false;
};

/// The tick's copy of the whole state for the snapshot thread (WorldSnapshot): sized to the
/// scene when it is prepared, filled by the tick without allocating, read by the snapshot thread.
struct WorldCopy {
  core::State state;
  std::uint32_t generation = 0;
  std::uint8_t reason = 0;  ///< kudaku_SNAPSHOT_*
  bool ready = false;       ///< filled and not yet taken by the snapshot thread
};

/// One scene ready to run: the World and every buffer sized to it.
struct PreparedScene {
  LoadedScene scene;
  std::unique_ptr<core::World> world;
  std::vector<ToolChannel> tools;
  std::vector<std::int32_t> channel_of_body;  ///< body -> index into tools, or -1
  std::vector<std::uint32_t> tool_ids;        ///< tools[i].tool_id
  Snapshot snapshot, worker_snapshot;
  std::vector<dds::Sample<kudaku_BodyState>> state_samples;  ///< one per body (publisher)
  std::unique_ptr<SurfaceFeed> surface_feed;                 ///< BodySurface (publisher)
  std::vector<dds::Sample<kudaku_BodySurface>> surface_samples;  ///< one per body (publisher)
  WorldCopy world_copy;
  std::uint64_t snapshot_every_ticks = 0;  ///< config snapshot_every in this scene's ticks; 0: off
};

/// Builds the World and every buffer (allocates; never on the tick). Throws what the World's
/// constructor throws (std::bad_alloc, std::invalid_argument, ...).
std::unique_ptr<PreparedScene> prepare_scene(LoadedScene scene, const config::ServerConfig& config,
                                             const haptics::DeviceProfile& profile);

}  // namespace kudaku::server
