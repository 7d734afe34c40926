#include "config/server_config.hpp"

#include <filesystem>

#include "config/yaml_fields.hpp"

namespace kudaku::config {

namespace {

constexpr Range kPeriod = Range::open_closed(0.0, 0.1);           // s
constexpr IntRange kEvery{1, 100000};                              // ticks
constexpr Range kSnapshotEvery = Range::closed(0.0, 86400.0);      // s
constexpr Range kPositive = Range::open(0.0, 1e9);
constexpr Range kNonNegative = Range::closed_open(0.0, 1e9);
constexpr Range kWatchdog = Range::open_closed(0.0, 10.0);         // s
constexpr Range kRamp = Range::closed(0.0, 10.0);                  // s
constexpr Range kQuatTol = Range::open_closed(0.0, 0.5);
constexpr Range kWorkspace = Range::closed(-100.0, 100.0);          // m
constexpr IntRange kDomain{0, 231};
constexpr IntRange kMaxTools{1, 256};
constexpr Range kDeadline = Range::closed(0.001, 10.0);
constexpr IntRange kPriority{0, 99};
constexpr IntRange kCpu{-1, 1023};
constexpr IntRange kStepThreads{1, 8};
constexpr Range kEngageRamp = Range::closed(0.0, 10.0);           // s
constexpr Range kAnchorSpeed = Range::open_closed(0.0, 10.0);     // m/s
constexpr Range kAnchorAngularSpeed = Range::open_closed(0.0, 100.0);  // rad/s
constexpr Range kAnchorSettle = Range::closed(0.0, 10.0);         // s
constexpr Range kFileBytes = Range::closed(1.0, 1e9);
constexpr Range kMaxMasses = Range::closed(1.0, 1e8);
constexpr Range kStepBudget = Range::open_closed(0.0, 100.0);
constexpr Range kStepCost = Range::closed(0.0, 1e6);              // us
constexpr IntRange kMaxClients{1, 4096};
constexpr IntRange kRequestsPerTick{1, 1024};

void read_choice(const MapFields& m, std::string_view key, std::string& out,
                 std::initializer_list<std::string_view> allowed) {
  const Field f = m.get(key);
  if (!f.present()) return;
  const std::string v = f.string();
  std::string list;
  for (std::string_view a : allowed) {
    if (v == a) {
      out = v;
      return;
    }
    if (!list.empty()) list += ", ";
    list += a;
  }
  f.fail("allowed values: " + list);
}

ServerConfig read(const Field& root) {
  ServerConfig c;
  if (root.is_null() || !root.present()) return c;  // an empty file: all defaults
  if (!root.is_map()) root.fail_type("a map of server keys (scene, period, device, ...)");
  const MapFields m = root.map({"scene", "period", "state_every", "snapshot_every",
                                "profile_every", "log_level", "device", "safety", "dds", "rt",
                                "scenes", "control"});
  m.read("scene", c.scene);
  m.read("period", c.period_s, kPeriod, "s");
  m.read("state_every", c.state_every_ticks, kEvery, "ticks");
  m.read("snapshot_every", c.snapshot_every_s, kSnapshotEvery, "s");
  m.read("profile_every", c.profile_every_ticks, kEvery, "ticks");
  read_choice(m, "log_level", c.log_level, {"trace", "debug", "info", "warn", "error"});

  if (const Field f = m.get("device"); f.present()) {
    const MapFields d = f.map({"profile", "max_force", "max_torque", "stiffness", "damping",
                               "max_force_rate", "max_tool_speed", "max_tool_angular_speed"});
    read_choice(d, "profile", c.device.profile, {"touch", "omni", "falcon", "omega", "none"});
    d.read("max_force", c.device.max_force_n, kNonNegative, "N");
    d.read("max_torque", c.device.max_torque_nm, kNonNegative, "N m");
    d.read("stiffness", c.device.coupling_stiffness_n_per_m, kPositive, "N/m");
    d.read("damping", c.device.coupling_damping_ns_per_m, kNonNegative, "N s/m");
    d.read("max_force_rate", c.device.max_force_rate_n_per_s, kNonNegative, "N/s");
    d.read("max_tool_speed", c.device.max_tool_speed_m_per_s, kPositive, "m/s");
    d.read("max_tool_angular_speed", c.device.max_tool_angular_speed_rad_per_s, kPositive, "rad/s");
  }
  if (const Field f = m.get("safety"); f.present()) {
    const MapFields s = f.map({"watchdog_timeout", "watchdog_ramp", "quaternion_tolerance",
                               "speed_policy", "workspace", "engage_ramp", "anchor_speed",
                               "anchor_angular_speed", "anchor_settle"});
    s.read("watchdog_timeout", c.safety.watchdog_timeout_s, kWatchdog, "s");
    s.read("watchdog_ramp", c.safety.watchdog_ramp_s, kRamp, "s");
    s.read("quaternion_tolerance", c.safety.quaternion_tolerance, kQuatTol);
    read_choice(s, "speed_policy", c.safety.speed_policy, {"reanchor", "reject"});
    s.read("engage_ramp", c.safety.engage_ramp_s, kEngageRamp, "s");
    s.read("anchor_speed", c.safety.anchor_speed_m_per_s, kAnchorSpeed, "m/s");
    s.read("anchor_angular_speed", c.safety.anchor_angular_speed_rad_per_s, kAnchorAngularSpeed,
           "rad/s");
    s.read("anchor_settle", c.safety.anchor_settle_s, kAnchorSettle, "s");
    if (const Field w = s.get("workspace"); w.present()) {
      const MapFields ws = w.map({"min", "max"});
      if (const Field v = ws.get("min"); v.present()) c.safety.workspace_min_m = v.vec3(kWorkspace, "m");
      if (const Field v = ws.get("max"); v.present()) c.safety.workspace_max_m = v.vec3(kWorkspace, "m");
      for (int i = 0; i < 3; ++i) {
        if (c.safety.workspace_min_m[i] >= c.safety.workspace_max_m[i]) {
          const Field blame = ws.get("max").present() ? ws.get("max") : ws.get("min");
          blame.fail("workspace min must be below max on every axis (axis " +
                     std::string(1, "xyz"[i]) + ": " + format_number(c.safety.workspace_min_m[i]) +
                     " >= " + format_number(c.safety.workspace_max_m[i]) + ")");
        }
      }
    }
  }
  if (const Field f = m.get("dds"); f.present()) {
    const MapFields d = f.map({"domain", "config", "max_tools", "command_deadline",
                               "feedback_deadline"});
    d.read("domain", c.dds.domain_id, kDomain);
    d.read("config", c.dds.config_file, /*allow_empty=*/true);
    d.read("max_tools", c.dds.max_tools, kMaxTools);
    d.read("command_deadline", c.dds.command_deadline_s, kDeadline, "s");
    d.read("feedback_deadline", c.dds.feedback_deadline_s, kDeadline, "s");
  }
  if (const Field f = m.get("scenes"); f.present()) {
    const MapFields sc = f.map({"dir", "max_file_bytes", "max_masses", "step_budget",
                                "step_cost_per_mass"});
    sc.read("dir", c.scenes.dir);
    double bytes = static_cast<double>(c.scenes.max_file_bytes);
    sc.read("max_file_bytes", bytes, kFileBytes, "bytes");
    c.scenes.max_file_bytes = static_cast<std::uint64_t>(bytes);
    double masses = static_cast<double>(c.scenes.max_masses);
    sc.read("max_masses", masses, kMaxMasses);
    c.scenes.max_masses = static_cast<std::uint64_t>(masses);
    sc.read("step_budget", c.scenes.step_budget, kStepBudget, "of the period");
    sc.read("step_cost_per_mass", c.scenes.step_cost_per_mass_us, kStepCost, "us");
  }
  if (const Field f = m.get("control"); f.present()) {
    const MapFields ct = f.map({"max_clients", "max_requests_per_tick"});
    ct.read("max_clients", c.control.max_clients, kMaxClients);
    ct.read("max_requests_per_tick", c.control.max_requests_per_tick, kRequestsPerTick);
  }
  if (const Field f = m.get("rt"); f.present()) {
    const MapFields r = f.map({"priority", "cpu", "mlock", "step_threads"});
    r.read("priority", c.rt.priority, kPriority);
    r.read("cpu", c.rt.cpu, kCpu);
    r.read("mlock", c.rt.mlock);
    r.read("step_threads", c.rt.step_threads, kStepThreads);
  }
  return c;
}

ServerConfig load(Document doc, const std::vector<std::string>& overrides) {
  for (const std::string& o : overrides) doc.apply_override(o);
  return read(doc.root());
}

bool overridden(const std::vector<std::string>& overrides, std::string_view prefix) {
  for (const std::string& o : overrides)
    if (o.rfind(prefix, 0) == 0) return true;
  return false;
}

}  // namespace

ServerConfig load_server_config_file(const std::string& path,
                                     const std::vector<std::string>& overrides) {
  ServerConfig c = load(Document::load_file(path), overrides);
  namespace fs = std::filesystem;
  if (!overridden(overrides, "scene=") && fs::path(c.scene).is_relative()) {
    c.scene = (fs::path(path).parent_path() / c.scene).lexically_normal().string();
  }
  if (!overridden(overrides, "scenes.dir=") && fs::path(c.scenes.dir).is_relative()) {
    c.scenes.dir = (fs::path(path).parent_path() / c.scenes.dir).lexically_normal().string();
  }
  if (!overridden(overrides, "dds.config=") && !c.dds.config_file.empty() &&
      fs::path(c.dds.config_file).is_relative()) {
    c.dds.config_file = (fs::path(path).parent_path() / c.dds.config_file).lexically_normal().string();
  }
  return c;
}

ServerConfig load_server_config_string(const std::string& yaml_text,
                                       const std::string& source_name,
                                       const std::vector<std::string>& overrides) {
  return load(Document::parse(yaml_text, source_name), overrides);
}

}  // namespace kudaku::config
