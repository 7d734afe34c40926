// Haptic tools (docs/model.md, "Tools"): the virtual couplings from each handle mass to where the
// commanded pose puts it, the compression-only contact springs of a tool's masses, and the
// reaction the device renders. The surface contact of a capsule tool is contact_tool_surface.cpp. On the calling thread (a tool has tens of masses).
#include <chrono>
#include <cmath>

#include "core/phases.hpp"

namespace kudaku::core {

void tool_begin_step(StepContext& c) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  const State& st = c.state;
  std::size_t h = 0;
  for (std::size_t k = 0; k < m.tools.size(); ++k) {
    const Model::Tool& tool = m.tools[k];
    const Mat3 R = st.tool_target_orientation[k].toRotationMatrix();
    const Mat3 R0 = st.tool_previous_orientation[k].toRotationMatrix();
    for (std::size_t j = 0; j < tool.handle.size(); ++j, ++h) {
      const Vec3& r = tool.handle_offset_m[j];
      w.handle_target0_m[h] = st.tool_previous_position_m[k] + R0 * r;
      w.handle_target1_m[h] = st.tool_target_position_m[k] + R * r;
      w.handle_target_velocity[h] = (w.handle_target1_m[h] - w.handle_target0_m[h]) / m.dt_s;
    }
    w.wrench_force_sum[k].setZero();
    w.wrench_torque_sum[k].setZero();
    w.wrench[k].contacts = 0;
  }
}

namespace {

// A mass of a tool that touches bodies with its capsule (contact_tool_surface.cpp), not springs.
bool surface_tool_mass(const Model& m, Index i) {
  const std::int32_t t = m.tool_of_body[m.body_of_mass[i]];
  return t >= 0 && m.tools[static_cast<std::size_t>(t)].surface;
}

// The tool contact springs at the current positions: pairs of the tool list closer than the
// tool contact distance, in the list's (a, b) order. Returns how many.
std::size_t find_tool_springs(StepContext& c) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  const Vec3* x = c.state.position_m.data();
  const double dc = m.tool_contact_distance_m;
  std::size_t count = 0;
  const ContactList& L = w.live();
  for (std::size_t k = 0; k < L.tool_list_count; ++k) {
    const IndexPair& p = L.tool_list_pairs[k];
    if (w.mass_spring_count[p.a] == 0 || w.mass_spring_count[p.b] == 0) continue;  // debris
    if (surface_tool_mass(m, p.a) || surface_tool_mass(m, p.b)) continue;  // contact_tool_surface.cpp
    const double dx = x[p.b].x() - x[p.a].x(), dy = x[p.b].y() - x[p.a].y(), dz = x[p.b].z() - x[p.a].z();
    const double d2 = (dx * dx + dy * dy) + dz * dz;
    if (!(d2 < dc * dc)) continue;
    w.tool_springs[count++] = {d2, p.a, p.b};
  }
  w.tool_spring_count = count;
  return count;
}

void count_tool_contact(StepContext& c, Index a, Index b) {
  for (const Index i : {a, b}) {
    const std::int32_t t = c.model.tool_of_body[c.model.body_of_mass[i]];
    if (t >= 0) ++c.scratch.wrench[static_cast<std::size_t>(t)].contacts;
  }
}

}  // namespace

void tool_forces_substep(StepContext& c, int k) {
  const Model& m = c.model;
  if (m.tools.empty()) return;
  Scratch& w = c.scratch;
  const State& st = c.state;
  const Vec3* x = st.position_m.data();
  const Vec3* v = st.velocity_m_per_s.data();
  // Contact springs: f = min(0, k (l - d) + c dl/dt) along the line of centres (no adhesion).
  for (ToolWrench& tw : w.wrench) tw.contacts = 0;
  const std::size_t count = find_tool_springs(c);
  Index active = 0;
  for (std::size_t q = 0; q < count; ++q) {
    const ContactPair& p = w.tool_springs[q];
    const double l = std::sqrt(p.dist2);
    if (l < kMinSpringLength) continue;
    const Vec3 u = (x[p.b] - x[p.a]) / l;
    const double rate = u.dot(v[p.b] - v[p.a]);
    const double tension = std::min(0.0, m.tool_contact_k * (l - m.tool_contact_distance_m) + m.tool_contact_c * rate);
    w.ext_force[p.a] += tension * u;
    w.ext_force[p.b] -= tension * u;
    count_tool_contact(c, p.a, p.b);
    ++active;
  }
  c.profile.tool_contacts = active;
  if (!w.tool_capsule.empty()) {
    const auto t0 = std::chrono::steady_clock::now();
    tool_surface_contact(c);
    c.profile.tool_contact_us += std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  }
  // Couplings, toward the targets at the end of this substep (moving in a straight line over the
  // step at the commanded velocity).
  const double phi = static_cast<double>(k + 1) / static_cast<double>(m.substeps);
  std::size_t h = 0;
  for (std::size_t t = 0; t < m.tools.size(); ++t) {
    const Model::Tool& tool = m.tools[t];
    const Vec3 centre = st.tool_previous_position_m[t] +
                        phi * (st.tool_target_position_m[t] - st.tool_previous_position_m[t]);
    // The coupling's total force saturates at tool.max_force_n (the device's clamp): each handle
    // mass's force scaled by the same share, so the tool is never pushed harder than the device
    // renders and cannot be driven through a body by a hand that goes on past the clamp.
    double scale = 1.0;
    if (tool.max_force_n > 0.0) {
      Vec3 total = Vec3::Zero();
      for (std::size_t j = 0; j < tool.handle.size(); ++j) {
        const Index i = tool.handle[j];
        const Vec3 target = w.handle_target0_m[h + j] + phi * (w.handle_target1_m[h + j] - w.handle_target0_m[h + j]);
        total += tool.k_per_mass * (target - x[i]) + tool.c_per_mass * (w.handle_target_velocity[h + j] - v[i]);
      }
      const double mag = total.norm();
      if (mag > tool.max_force_n) scale = tool.max_force_n / mag;
    }
    for (std::size_t j = 0; j < tool.handle.size(); ++j, ++h) {
      const Index i = tool.handle[j];
      const Vec3 target = w.handle_target0_m[h] + phi * (w.handle_target1_m[h] - w.handle_target0_m[h]);
      const Vec3 f = scale * (tool.k_per_mass * (target - x[i]) + tool.c_per_mass * (w.handle_target_velocity[h] - v[i]));
      w.ext_force[i] += f;
      w.wrench_force_sum[t] -= f;
      w.wrench_torque_sum[t] -= (target - centre).cross(f);
    }
  }
  w.ext_used = true;
}

void tool_forces_implicit(StepContext& c) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  w.tool_spring_count = 0;
  if (m.tools.empty()) return;
  const State& st = c.state;
  const Vec3* x = st.position_m.data();
  const Vec3* v = st.velocity_m_per_s.data();
  const double h = m.dt_s;
  for (ToolWrench& tw : w.wrench) tw.contacts = 0;
  const std::size_t count = find_tool_springs(c);
  Index active = 0;
  for (std::size_t q = 0; q < count; ++q) {
    const ContactPair& p = w.tool_springs[q];
    const double l = std::sqrt(p.dist2);
    w.tool_spring_block[q] = Scratch::Block{0, 0, 0, 0, 0};
    if (l < kMinSpringLength) continue;
    const Vec3 u = (x[p.b] - x[p.a]) / l;
    const double rate = u.dot(v[p.b] - v[p.a]);
    const double tension = std::min(0.0, m.tool_contact_k * (l - m.tool_contact_distance_m) + m.tool_contact_c * rate);
    w.ext_force[p.a] += tension * u;
    w.ext_force[p.b] -= tension * u;
    const Vec3 kv = (h * h) * ((m.tool_contact_k * rate) * u);
    w.ext_rhs[p.a] += kv;
    w.ext_rhs[p.b] -= kv;
    const double alpha = h * m.tool_contact_c + h * h * m.tool_contact_k;
    w.tool_spring_block[q] = Scratch::Block{u.x(), u.y(), u.z(), alpha, 0.0};
    const std::array<double, 6> blk{alpha * u.x() * u.x(), alpha * u.x() * u.y(), alpha * u.x() * u.z(),
                                    alpha * u.y() * u.y(), alpha * u.y() * u.z(), alpha * u.z() * u.z()};
    for (const Index i : {p.a, p.b}) {
      for (int j = 0; j < 6; ++j) w.ext_precond[i][static_cast<std::size_t>(j)] += blk[static_cast<std::size_t>(j)];
    }
    count_tool_contact(c, p.a, p.b);
    ++active;
  }
  c.profile.tool_contacts = active;
  // Couplings toward the targets at the end of the step, moving at the commanded velocity; their
  // stiffness and damping are in the system's diagonal (Scratch::diag_mass).
  std::size_t hh = 0;
  for (const Model::Tool& tool : m.tools) {
    for (std::size_t j = 0; j < tool.handle.size(); ++j, ++hh) {
      const Index i = tool.handle[j];
      w.ext_force[i] += tool.k_per_mass * (w.handle_target1_m[hh] - x[i]) +
                        tool.c_per_mass * (w.handle_target_velocity[hh] - v[i]);
      w.ext_rhs[i] -= (h * h * tool.k_per_mass) * v[i];  // h (df/dx) v h with df/dx = -k I
    }
  }
  w.ext_used = true;
}

void tool_end_step(StepContext& c) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  const State& st = c.state;
  if (m.integrator == Integrator::kSymplectic) {
    // The mean of the reactions over the substeps: the momentum the couplings exchanged, over dt.
    const double inv = 1.0 / static_cast<double>(m.substeps);
    for (std::size_t t = 0; t < m.tools.size(); ++t) {
      w.wrench[t].force_n = inv * w.wrench_force_sum[t];
      w.wrench[t].torque_nm = inv * w.wrench_torque_sum[t];
    }
    return;
  }
  std::size_t h = 0;
  for (std::size_t t = 0; t < m.tools.size(); ++t) {
    const Model::Tool& tool = m.tools[t];
    Vec3 force = Vec3::Zero(), torque = Vec3::Zero();
    for (std::size_t j = 0; j < tool.handle.size(); ++j, ++h) {
      const Index i = tool.handle[j];
      const Vec3 arm = w.handle_target1_m[h] - st.tool_target_position_m[t];
      const Vec3 f = tool.k_per_mass * (st.position_m[i] - w.handle_target1_m[h]) +
                     tool.c_per_mass * (st.velocity_m_per_s[i] - w.handle_target_velocity[h]);
      force += f;
      torque += arm.cross(f);
    }
    w.wrench[t].force_n = force;
    w.wrench[t].torque_nm = torque;
  }
}

}  // namespace kudaku::core
