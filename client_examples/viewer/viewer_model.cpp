#include "viewer/viewer_model.hpp"

#include <algorithm>
#include <limits>

namespace kudaku::viewer {

void ViewerModel::apply_topology(const kudaku_BodyTopology& t) {
  Body b;
  b.id = t.body_id;
  b.generation = t.generation;
  b.name = t.name ? t.name : "";
  b.is_tool = t.is_tool;
  b.mass_count = t.mass_count;
  b.spacing = t.spacing;
  const uint32_t n = t.springs._length;
  b.spring_a.reserve(n);
  b.spring_b.reserve(n);
  for (uint32_t i = 0; i < n; ++i) {
    const auto& s = t.springs._buffer[i];
    // Keep the spring index aligned with BodyState.spring_state: a bad pair is kept as a
    // degenerate spring (0, 0), which draws nothing.
    const bool ok = s.a < t.mass_count && s.b < t.mass_count;
    b.spring_a.push_back(ok ? s.a : 0);
    b.spring_b.push_back(ok ? s.b : 0);
  }
  bodies_[b.id] = std::move(b);
  ++scene_serial_;
}

bool ViewerModel::apply_state(const kudaku_BodyState& s) {
  const auto it = bodies_.find(s.body_id);
  if (it == bodies_.end()) {
    ++dropped_states_;
    return false;
  }
  Body& b = it->second;
  if (s.generation != b.generation || s.positions._length != b.mass_count ||
      s.spring_state._length != b.spring_a.size()) {
    ++dropped_states_;
    return false;
  }
  b.has_state = true;
  b.tick = s.tick;
  b.position.resize(3 * static_cast<std::size_t>(b.mass_count));
  for (uint32_t i = 0; i < b.mass_count; ++i) {
    b.position[3 * i + 0] = s.positions._buffer[i].x;
    b.position[3 * i + 1] = s.positions._buffer[i].y;
    b.position[3 * i + 2] = s.positions._buffer[i].z;
  }
  b.spring_state.assign(s.spring_state._buffer, s.spring_state._buffer + s.spring_state._length);
  b.fragment_count = s.fragment_count;
  b.outcome = s.outcome;
  return true;
}

client::BodySurfaceMesh::Result ViewerModel::apply_surface(const kudaku_BodySurface& s) {
  SurfaceCopy& c = surfaces_[s.body_id];
  // The masses are checked against the topology when drawing (it may arrive later).
  const auto r = c.mesh.apply(s, std::numeric_limits<uint32_t>::max());
  if (r == client::BodySurfaceMesh::Result::kApplied) {
    c.max_mass = 0;
    for (const auto& t : c.mesh.triangles())
      for (const uint32_t m : t.mass) c.max_mass = std::max(c.max_mass, m + 1);
  } else if (r == client::BodySurfaceMesh::Result::kGap ||
             r == client::BodySurfaceMesh::Result::kInvalid) {
    ++surface_problems_;
  }
  return r;
}

const client::BodySurfaceMesh* ViewerModel::surface(const Body& b) const {
  const auto it = surfaces_.find(b.id);
  if (it == surfaces_.end()) return nullptr;
  const SurfaceCopy& c = it->second;
  // An empty surface (a body with no whole cell: a chain, single masses) is drawn as its wire frame.
  if (!c.mesh.valid() || c.mesh.generation() != b.generation || c.max_mass > b.mass_count ||
      c.mesh.triangles().empty())
    return nullptr;
  return &c.mesh;
}

void ViewerModel::apply_status(const kudaku_SimStatus& s, int64_t now_ns) {
  status_ = s;
  has_status_ = true;
  status_received_ns_ = now_ns;
  if (now_ns - max_step_window_start_ns_ > 1'000'000'000) {
    max_step_ns_ = std::max(max_step_window_ns_, s.step_compute_ns);
    max_step_window_ns_ = 0;
    max_step_window_start_ns_ = now_ns;
  }
  max_step_window_ns_ = std::max(max_step_window_ns_, s.step_compute_ns);
  max_step_ns_ = std::max(max_step_ns_, s.step_compute_ns);
}

void ViewerModel::apply_feedback(const kudaku_ToolFeedback& f, int64_t now_ns) {
  ToolInfo& t = tools_[f.tool_id];
  if (t.window_server_ns == 0 || f.tick < t.window_tick) {  // first sample, or a new scene
    t.window_tick = f.tick;
    t.window_server_ns = f.server_time_ns;
    t.rate_hz = 0;
  } else if (f.server_time_ns - t.window_server_ns >= 500'000'000) {
    t.rate_hz = static_cast<double>(f.tick - t.window_tick) * 1e9 /
                static_cast<double>(f.server_time_ns - t.window_server_ns);
    t.window_tick = f.tick;
    t.window_server_ns = f.server_time_ns;
  }
  t.last = f;
  t.received_ns = now_ns;
}

void ViewerModel::server_lost() {
  for (auto& [id, b] : bodies_) b.fresh = false;
  tools_.clear();
  has_status_ = false;
  max_step_ns_ = max_step_window_ns_ = 0;
  ++scene_serial_;
}

double ViewerModel::status_age_s(int64_t now_ns) const {
  return has_status_ ? static_cast<double>(now_ns - status_received_ns_) * 1e-9 : 1e9;
}

bool ViewerModel::server_live(int64_t now_ns) const {
  return topology_matched_ && has_status_ && status_age_s(now_ns) < kSilentAfterS;
}

std::vector<const Body*> ViewerModel::drawable(int64_t now_ns) const {
  std::vector<const Body*> out;
  const bool live = server_live(now_ns);
  for (const auto& [id, b] : bodies_) {
    if (!b.has_state) continue;
    if (live && (!b.fresh || b.generation != status_.generation)) continue;
    out.push_back(&b);
  }
  return out;
}

const char* outcome_name(uint8_t outcome) {
  switch (outcome) {
    case kudaku_OUTCOME_STABILITY: return "stability";
    case kudaku_OUTCOME_CRACK: return "crack";
    case kudaku_OUTCOME_CRUSH: return "crush";
    case kudaku_OUTCOME_DISUNION: return "disunion";
    case kudaku_OUTCOME_SMASH: return "smash";
    case kudaku_OUTCOME_DENT: return "dent";
    default: return "?";
  }
}

const char* run_state_name(kudaku_RunState s) {
  switch (s) {
    case kudaku_RUN_STATE_LOADING: return "loading";
    case kudaku_RUN_STATE_RUNNING: return "running";
    case kudaku_RUN_STATE_PAUSED: return "paused";
    case kudaku_RUN_STATE_STOPPING: return "stopping";
    default: return "?";
  }
}

std::string tool_flag_names(uint32_t flags) {
  std::string out;
  auto add = [&](uint32_t bit, const char* name) {
    if (!(flags & bit)) return;
    if (!out.empty()) out += ' ';
    out += name;
  };
  add(kudaku_TOOL_FLAG_CLAMPED, "CLAMPED");
  add(kudaku_TOOL_FLAG_WATCHDOG, "WATCHDOG");
  add(kudaku_TOOL_FLAG_REJECTED_INPUT, "REJECTED_INPUT");
  add(kudaku_TOOL_FLAG_DISENGAGED, "DISENGAGED");
  add(kudaku_TOOL_FLAG_RATE_LIMITED, "RATE_LIMITED");
  return out;
}

}  // namespace kudaku::viewer
