#include "haptic_study/closed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <cstdio>
#include <stdexcept>

#include "app/scene_loading.hpp"
#include "haptics/output_shaper.hpp"

namespace kudaku::haptics_study {

LoopResult run_closed_loop(const LoopSetup& s, const tool::Motion& motion) {
  if (s.delay_ticks < 0 || s.delay_ticks > 100)
    throw std::invalid_argument("delay_ticks " + std::to_string(s.delay_ticks) + ": allowed [0, 100]");
  const double duration = s.duration_s > 0 ? s.duration_s : motion.duration();
  if (!std::isfinite(duration) || duration <= 0)
    throw std::invalid_argument("the run needs a finite duration (the motion's or duration_s)");
  // The tool body starts where the script starts (as the server's re-anchoring puts it there
  // with zero force before a person's first contact).
  const tool::MotionSample first = motion.at(0.0);
  server::LoadedScene scene = server::load_scene_for_device(s.scene_path, s.scene_overrides, s.profile);
  for (const core::BodyDesc& b : scene.desc.bodies) {
    if (!b.tool.enabled) continue;
    const core::Vec3 p0(first.position.x, first.position.y, first.position.z);
    if ((b.position_m - p0).norm() > 1e-12) {
      std::vector<std::string> o = s.scene_overrides;
      char buf[200];
      std::snprintf(buf, sizeof buf, "bodies.%s.position=[%.17g,%.17g,%.17g]", b.name.c_str(), p0.x(), p0.y(), p0.z());
      o.emplace_back(buf);
      scene = server::load_scene_for_device(s.scene_path, o, s.profile);
    }
    break;
  }
  if (s.threads < 1 || s.threads > 64)
    throw std::invalid_argument("threads " + std::to_string(s.threads) + ": allowed [1, 64]");
  core::WorldOptions wo;
  wo.threads = s.threads;
  core::World world(scene.desc, wo);
  const core::Model& m = world.model();
  if (m.tools.size() != 1) throw std::invalid_argument(s.scene_path + ": needs exactly one tool body");
  const double dt = m.dt_s;
  haptics::ShaperConfig sc;
  sc.tick_s = dt;
  haptics::OutputShaper shaper(s.profile, sc);
  const haptics::ShapeInput on{.output_on = true, .disengaged = false, .ticks_since_command = 0, .gain = 1.0};

  std::optional<hand::HandModel> hand_model;
  if (s.grip)
    hand_model.emplace(hand::HandParams{s.device_mass_kg, *s.grip, s.hand_substeps}, first.position);
  client::Vec3 pose = first.position;
  client::Vec3 prev_pose = pose;
  const core::Quat q(first.orientation.w, first.orientation.x, first.orientation.y, first.orientation.z);
  // The tool starts where the script starts (the server re-anchors it there on the first
  // command, and its engage ramp starts in free space: left out here).
  world.set_tool_target(0, core::Vec3(pose.x, pose.y, pose.z), q);

  std::vector<bool> is_tool_body(m.bodies.size(), false);
  for (const auto& t : m.tools) is_tool_body[t.body] = true;

  const auto ticks = static_cast<std::size_t>(std::llround(duration / dt));
  LoopResult r;
  r.trace.reserve(ticks);
  r.kinetic_j.reserve(ticks);
  r.substeps = m.substeps;
  std::deque<client::Vec3> in_flight;  // forces computed, not yet rendered
  double energy_open_j = 0;
  double step_sum_us = 0;
  std::vector<double> step_us;
  step_us.reserve(ticks);
  core::Index yielded = 0, broken = 0;
  std::int64_t fragments = -1;
  for (std::size_t k = 0; k < ticks; ++k) {
    // The server's tick with the pose sampled at the start of the period.
    world.set_tool_target(0, core::Vec3(pose.x, pose.y, pose.z), q);
    world.step();
    const core::StepProfile& p = world.profile();
    step_sum_us += p.total_us;
    r.max_step_us = std::max(r.max_step_us, p.total_us);
    step_us.push_back(p.total_us);
    // The bodies' counts change only in a step that yielded or broke a spring.
    if (p.springs_yielded > 0 || p.springs_broken > 0 || fragments < 0) {
      yielded = broken = 0;
      fragments = 0;
      for (std::size_t b = 0; b < m.bodies.size(); ++b) {
        if (is_tool_body[b]) continue;
        const core::BodyStats st = world.body_stats(static_cast<core::Index>(b));
        yielded += st.yielded;
        broken += st.broken;
        fragments += st.fragments;
      }
    }
    const core::ToolWrench& w = world.tool_wrench(0);
    const haptics::ShapedOutput out = shaper.shape(
        {w.force_n.x(), w.force_n.y(), w.force_n.z()}, {w.torque_nm.x(), w.torque_nm.y(), w.torque_nm.z()}, on);
    in_flight.push_back({out.force_n[0], out.force_n[1], out.force_n[2]});
    client::Vec3 render{};
    if (in_flight.size() > static_cast<std::size_t>(s.delay_ticks)) {
      render = in_flight.front();
      in_flight.pop_front();
    }
    r.kinetic_j.push_back(world.kinetic_energy_j());
    r.body_kinetic_max_j = std::max(r.body_kinetic_max_j, r.kinetic_j.back());
    // The device over the period that follows.
    const double t1 = static_cast<double>(k + 1) * dt;
    const tool::MotionSample aim = motion.at(t1);
    prev_pose = pose;
    hand::TraceRow row;
    row.t_s = t1;
    row.reference_m = aim.position;
    if (hand_model) {
      hand_model->step(aim.position, render, dt);
      pose = hand_model->position_m();
      row.velocity_m_per_s = hand_model->velocity_m_per_s();
      row.energy_j = hand_model->energy_delivered_j();
    } else {
      pose = aim.position;
      row.velocity_m_per_s = (1.0 / dt) * (pose - prev_pose);
      energy_open_j += client::dot(render, pose - prev_pose);
      row.energy_j = energy_open_j;
    }
    row.position_m = pose;
    row.force_n = render;
    row.contacts = static_cast<std::uint32_t>(w.contacts);
    row.flags = out.flags;
    row.yielded = yielded;
    row.broken = broken;
    row.fragments = fragments;
    r.trace.push_back(row);
  }
  r.figures = hand::figures(r.trace);
  r.mean_step_us = ticks > 0 ? step_sum_us / static_cast<double>(ticks) : 0.0;
  r.step_threads = world.step_threads();
  if (!step_us.empty()) {
    std::sort(step_us.begin(), step_us.end());
    const auto at = [&](double q) { return step_us[static_cast<std::size_t>(q * static_cast<double>(step_us.size() - 1))]; };
    r.p50_step_us = at(0.5);
    r.p99_step_us = at(0.99);
  }
  r.finite = world.all_finite();
  for (std::size_t b = 0; b < m.bodies.size(); ++b) {
    const core::BodyStats st = world.body_stats(static_cast<core::Index>(b));
    if (is_tool_body[b]) {
      r.tool_yielded += st.yielded;
      r.tool_broken += st.broken;
      continue;
    }
    r.springs += st.springs;
    r.broken += st.broken;
    r.yielded += st.yielded;
    r.fragments += st.fragments;
  }
  return r;
}

}  // namespace kudaku::haptics_study
