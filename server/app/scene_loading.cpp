#include "app/scene_loading.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "app/convert.hpp"
#include "config/scene_loader.hpp"
#include "rt/sched.hpp"

namespace kudaku::server {

namespace {

std::string number_text(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

haptics::ValidatorConfig validator_config(const config::ServerConfig& c,
                                          const haptics::DeviceProfile& p) {
  haptics::ValidatorConfig v;
  v.quaternion_tolerance = c.safety.quaternion_tolerance;
  v.workspace_min_m = c.safety.workspace_min_m;
  v.workspace_max_m = c.safety.workspace_max_m;
  v.max_speed_m_per_s = p.max_tool_speed_m_per_s;
  v.max_angular_speed_rad_per_s = p.max_tool_angular_speed_rad_per_s;
  v.speed_policy = c.safety.speed_policy == "reject" ? haptics::SpeedPolicy::kReject
                                                     : haptics::SpeedPolicy::kReanchor;
  v.tick_s = c.period_s;
  return v;
}

haptics::SessionConfig session_config(const config::ServerConfig& c,
                                      const haptics::DeviceProfile& p) {
  // The device's pose per tick (haptics/pose_timeline.hpp) within the validator's limits: its
  // speeds and workspace, and extrapolated no longer than the session keeps the tool.
  haptics::SessionConfig s;
  s.tick_s = c.period_s;
  s.timeline.tick_s = c.period_s;
  s.timeline.max_speed_m_per_s = p.max_tool_speed_m_per_s;
  s.timeline.max_angular_speed_rad_per_s = p.max_tool_angular_speed_rad_per_s;
  s.timeline.workspace_min_m = c.safety.workspace_min_m;
  s.timeline.workspace_max_m = c.safety.workspace_max_m;
  s.timeline.max_extrapolation_s = std::min(s.timeline.max_extrapolation_s,
                                            c.safety.watchdog_timeout_s + c.safety.watchdog_ramp_s);
  s.release_after_s = c.safety.watchdog_timeout_s + c.safety.watchdog_ramp_s;
  s.hold_ramp_s = c.safety.watchdog_ramp_s;
  s.engage_ramp_s = c.safety.engage_ramp_s;
  s.anchor_speed_m_per_s = c.safety.anchor_speed_m_per_s;
  s.anchor_angular_speed_rad_per_s = c.safety.anchor_angular_speed_rad_per_s;
  s.anchor_settle_s = c.safety.anchor_settle_s;
  return s;
}

}  // namespace

haptics::DeviceProfile make_profile(const config::DeviceConfig& d) {
  haptics::DeviceProfile p = haptics::builtin_profile(d.profile).value_or(haptics::DeviceProfile{});
  if (d.max_force_n >= 0) p.max_force_n = d.max_force_n;
  if (d.max_torque_nm >= 0) p.max_torque_nm = d.max_torque_nm;
  if (d.coupling_stiffness_n_per_m >= 0) p.coupling_stiffness_n_per_m = d.coupling_stiffness_n_per_m;
  if (d.coupling_damping_ns_per_m >= 0) p.coupling_damping_ns_per_m = d.coupling_damping_ns_per_m;
  if (d.max_force_rate_n_per_s >= 0) p.max_force_rate_n_per_s = d.max_force_rate_n_per_s;
  if (d.max_tool_speed_m_per_s >= 0) p.max_tool_speed_m_per_s = d.max_tool_speed_m_per_s;
  if (d.max_tool_angular_speed_rad_per_s >= 0)
    p.max_tool_angular_speed_rad_per_s = d.max_tool_angular_speed_rad_per_s;
  return p;
}

LoadedScene load_scene_text_for_device(std::string yaml, const std::string& source_name,
                                       const std::vector<std::string>& user_overrides,
                                       const haptics::DeviceProfile& profile,
                                       const config::SceneFiles& files) {
  LoadedScene s;
  s.path = source_name;
  s.yaml = std::move(yaml);
  const core::SceneDesc plain = config::load_scene_string(s.yaml, source_name, user_overrides, files);
  for (const core::BodyDesc& b : plain.bodies) {
    if (!b.tool.enabled) continue;
    s.overrides.push_back("bodies." + b.name + ".tool.stiffness=" +
                          number_text(profile.coupling_stiffness_n_per_m));
    s.overrides.push_back("bodies." + b.name + ".tool.damping=" +
                          number_text(profile.coupling_damping_ns_per_m));
    // The coupling never pushes the tool harder than the device renders (docs/haptics.md,
    // "Beyond the clamp").
    if (profile.max_force_n > 0.0)
      s.overrides.push_back("bodies." + b.name + ".tool.max_force=" + number_text(profile.max_force_n));
  }
  // The user's overrides last: they win.
  s.overrides.insert(s.overrides.end(), user_overrides.begin(), user_overrides.end());
  // The mesh files' content as read, last: a recording names each file (in the YAML) and its hash.
  for (const core::MeshSourceDesc& m : plain.meshes) s.overrides.push_back(m.hash_override + "=" + m.hash);
  s.desc = config::load_scene_string(s.yaml, source_name, s.overrides, files);
  return s;
}

LoadedScene load_scene_for_device(const std::string& path,
                                  const std::vector<std::string>& user_overrides,
                                  const haptics::DeviceProfile& profile) {
  // Read once: SceneInfo carries exactly what was loaded.
  return load_scene_text_for_device(config::read_text_file(path), path, user_overrides, profile);
}

std::unique_ptr<PreparedScene> prepare_scene(LoadedScene scene, const config::ServerConfig& config,
                                             const haptics::DeviceProfile& profile) {
  auto p = std::make_unique<PreparedScene>();
  p->scene = std::move(scene);
  core::WorldOptions wo;
  wo.threads = config.rt.step_threads;
  // The step's helper threads are part of the tick: they get its priority (not its CPU: they
  // are there to use another one).
  const int priority = config.rt.priority;
  wo.on_worker_start = [priority] {
    rt::set_thread_name("kudaku-step");
    if (priority > 0) (void)rt::set_fifo_priority(priority);
  };
  p->world = std::make_unique<core::World>(p->scene.desc, wo);
  const core::Model& m = p->world->model();
  p->channel_of_body.assign(m.bodies.size(), -1);
  haptics::ShaperConfig sc;
  sc.tick_s = config.period_s;
  sc.watchdog_timeout_s = config.safety.watchdog_timeout_s;
  sc.watchdog_ramp_s = config.safety.watchdog_ramp_s;
  const haptics::ValidatorConfig vc = validator_config(config, profile);
  const haptics::SessionConfig ssc = session_config(config, profile);
  p->tools.reserve(m.tools.size());
  for (core::Index k = 0; k < m.tools.size(); ++k) {
    const core::State& st = p->world->state();
    const haptics::Pose pose =
        to_haptics(st.tool_target_position_m[k], st.tool_target_orientation[k]);
    p->tools.push_back(ToolChannel{k, m.tools[k].body, haptics::CommandValidator(vc),
                                   haptics::ToolSession(ssc, pose),
                                   haptics::OutputShaper(profile, sc), {}});
    p->channel_of_body[m.tools[k].body] = static_cast<std::int32_t>(p->tools.size() - 1);
    p->tool_ids.push_back(m.tools[k].body);
  }
  for (Snapshot* s : {&p->snapshot, &p->worker_snapshot}) {
    s->positions.assign(m.mass_count(), core::Vec3::Zero());
    s->spring_state.assign(m.spring_count(), 0);
    s->fragments.assign(m.bodies.size(), 0);
    s->outcome.assign(m.bodies.size(), 0);
    s->ready = false;
  }
  p->world_copy.state = p->world->state();  // every vector at the scene's size
  if (config.snapshot_every_s > 0)
    p->snapshot_every_ticks = std::max<std::uint64_t>(
        1, static_cast<std::uint64_t>(std::llround(config.snapshot_every_s / m.dt_s)));
  p->state_samples.resize(m.bodies.size());
  for (core::Index b = 0; b < m.bodies.size(); ++b) {
    kudaku_BodyState& s = p->state_samples[b].get();
    s.body_id = b;
    dds::resize(s.positions, m.bodies[b].mass_count);
    dds::resize(s.spring_state, m.bodies[b].spring_count);
  }
  return p;
}

}  // namespace kudaku::server
