// What kudaku-view knows about the server, built from the DDS samples it takes each frame:
// the topology and newest state of every body, the newest SimStatus and per-tool feedback. No
// DDS calls and no GL here, so the generation and restart rules are plain code.
#pragma once

#include "dds/kudaku_dds.hpp"
#include "kudaku_client/surface.hpp"

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace kudaku::viewer {

struct Body {
  uint32_t id = 0;
  uint32_t generation = 0;
  std::string name;
  bool is_tool = false;
  uint32_t mass_count = 0;
  double spacing = 0;
  std::vector<uint32_t> spring_a, spring_b;  ///< per spring, mass indices (validated < mass_count)
  /// Topology received from the server currently matched (false once that server is gone).
  bool fresh = true;
  bool has_state = false;
  uint64_t tick = 0;
  std::vector<float> position;         ///< 3 per mass [m], world
  std::vector<uint8_t> spring_state;   ///< per spring: SPRING_*
  uint32_t fragment_count = 0;
  uint8_t outcome = 0;
};

struct ToolInfo {
  kudaku_ToolFeedback last{};
  int64_t received_ns = 0;  ///< viewer CLOCK_MONOTONIC when `last` was taken
  /// Feedback rate from the ticks the server stamped over its own clock [Hz]; 0 until measured.
  double rate_hz = 0;
  uint64_t window_tick = 0;
  int64_t window_server_ns = 0;
};

/// Seconds without a SimStatus after which the server counts as silent.
inline constexpr double kSilentAfterS = 1.0;

class ViewerModel {
 public:
  /// A new topology sample replaces the body (whatever its generation: a restarted server may
  /// count generations from the start again). Springs that name a mass out of range are dropped.
  void apply_topology(const kudaku_BodyTopology& t);
  /// Accepted only when the body's topology is known, the generation equals it and the sizes
  /// match; otherwise counted in dropped_states(). Returns whether it was accepted.
  bool apply_state(const kudaku_BodyState& s);
  void apply_status(const kudaku_SimStatus& s, int64_t now_ns);
  void apply_feedback(const kudaku_ToolFeedback& f, int64_t now_ns);
  /// A BodySurface sample (taken in order: every sample, not only the newest). Kept per body
  /// apart from the topology, which may arrive after it; drawn only with a topology and state of
  /// the same generation whose masses it fits (surface()). Returns what the copy made of it.
  client::BodySurfaceMesh::Result apply_surface(const kudaku_BodySurface& s);
  /// Body b's surface if there is a valid one that belongs to what is drawn of it, else null.
  const client::BodySurfaceMesh* surface(const Body& b) const;
  /// BodySurface samples refused (malformed) or that did not follow (a gap) since start; a late
  /// joiner's changes before its first full sample are not counted (they are expected).
  uint64_t surface_problems() const { return surface_problems_; }

  /// The server's topology writer went away (it exited): what we hold is from a dead server.
  void server_lost();

  /// True while a server is matched and its SimStatus arrives.
  bool server_live(int64_t now_ns) const;
  bool has_status() const { return has_status_; }
  const kudaku_SimStatus& status() const { return status_; }
  double status_age_s(int64_t now_ns) const;
  /// Largest step_compute_ns over the statuses taken in the last second [ns].
  int64_t recent_max_step_ns() const { return max_step_ns_; }

  /// The bodies to draw: with the server live, those of its current generation from it; with
  /// the server gone or silent, whatever state was last seen (drawn dimmed).
  std::vector<const Body*> drawable(int64_t now_ns) const;

  const std::map<uint32_t, Body>& bodies() const { return bodies_; }
  const std::map<uint32_t, ToolInfo>& tools() const { return tools_; }
  uint64_t dropped_states() const { return dropped_states_; }
  /// Increments whenever the drawn scene changes identity (topology arrived, server lost), so
  /// the camera can re-frame a new scene.
  uint64_t scene_serial() const { return scene_serial_; }
  void set_topology_matched(bool m) { topology_matched_ = m; }
  bool topology_matched() const { return topology_matched_; }

 private:
  std::map<uint32_t, Body> bodies_;
  std::map<uint32_t, ToolInfo> tools_;
  kudaku_SimStatus status_{};
  bool has_status_ = false;
  int64_t status_received_ns_ = 0;
  int64_t max_step_ns_ = 0, max_step_window_ns_ = 0;
  int64_t max_step_window_start_ns_ = 0;
  uint64_t dropped_states_ = 0;
  struct SurfaceCopy {
    client::BodySurfaceMesh mesh;
    uint32_t max_mass = 0;  ///< largest mass index of its triangles + 1
  };
  std::map<uint32_t, SurfaceCopy> surfaces_;
  uint64_t surface_problems_ = 0;
  uint64_t scene_serial_ = 0;
  bool topology_matched_ = false;
};

/// "stability", "crack", "crush", "disunion", "smash" (OUTCOME_*), or "?".
const char* outcome_name(uint8_t outcome);
/// "running", "paused", ...
const char* run_state_name(kudaku_RunState s);
/// TOOL_FLAG_* bits as "CLAMPED WATCHDOG ..." ("" for none).
std::string tool_flag_names(uint32_t flags);

}  // namespace kudaku::viewer
