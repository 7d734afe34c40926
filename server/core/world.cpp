#include "core/world.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/lattice.hpp"

namespace kudaku::core {

namespace {

using Clock = std::chrono::steady_clock;

double micros_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
}

std::uint32_t next_pow2(std::uint32_t v) {
  std::uint32_t p = 1;
  while (p < v) p <<= 1;
  return p;
}

std::uint32_t cell_hash(const std::array<std::int32_t, 3>& c) {
  const auto x = static_cast<std::uint32_t>(c[0]);
  const auto y = static_cast<std::uint32_t>(c[1]);
  const auto z = static_cast<std::uint32_t>(c[2]);
  return (x * 73856093u) ^ (y * 19349663u) ^ (z * 83492791u);
}

// Where a tool's commanded pose puts a handle mass (its body-frame offset), and how fast that point
// moves over the step: the commanded velocity of the coupling.
struct CommandedPose {
  CommandedPose(const State& s, std::size_t tool, double h)
      : pos(s.tool_target_position_m[tool]),
        pos0(s.tool_previous_position_m[tool]),
        R(s.tool_target_orientation[tool].toRotationMatrix()),
        R0(s.tool_previous_orientation[tool].toRotationMatrix()),
        dt(h) {}
  Vec3 arm(const Vec3& offset) const { return R * offset; }
  Vec3 velocity(const Vec3& offset, const Vec3& target) const {
    return (target - (pos0 + R0 * offset)) / dt;
  }
  Vec3 pos, pos0;
  Mat3 R, R0;
  double dt;
};

// Below this length a spring has no usable direction this step (only reachable under extreme
// crushing); it then contributes neither force nor stiffness.
constexpr double kMinSpringLength = 1e-12;

}  // namespace

World::World(const SceneDesc& scene) {
  if (!(scene.dt_s > 0.0)) throw std::invalid_argument("dt must be positive");
  model_.dt_s = scene.dt_s;
  model_.gravity_m_per_s2 = scene.gravity_m_per_s2;
  model_.floor = scene.floor;
  model_.contact_enabled = scene.contact.enabled;
  model_.tool_contact_k = scene.contact.tool_stiffness_n_per_m;
  model_.tool_contact_c = scene.contact.tool_damping_ns_per_m;
  model_.solver = scene.solver;
  model_.classifier = scene.classifier;

  double min_spacing = std::numeric_limits<double>::infinity();
  for (const BodyDesc& bd : scene.bodies) {
    const LatticeBody lat = build_lattice(bd.shape, bd.spacing_m);
    BodyInfo info;
    info.first_mass = model_.mass_count();
    info.mass_count = static_cast<Index>(lat.positions_m.size());
    info.first_spring = model_.spring_count();
    info.spring_count = static_cast<Index>(lat.springs.size());
    info.material = bd.material;
    const Index body_index = static_cast<Index>(model_.bodies.size());
    model_.bodies.push_back(info);
    model_.body_names.push_back(bd.name);
    min_spacing = std::min(min_spacing, bd.spacing_m);

    const Mat3 R = bd.orientation.normalized().toRotationMatrix();
    // The handle: the masses farthest back along the drive velocity (ties by index).
    std::vector<std::uint8_t> driven(lat.positions_m.size(), 0);
    if (bd.drive_handle_fraction > 0.0 && !lat.positions_m.empty()) {
      const Vec3 dir = bd.drive_velocity_m_per_s.norm() > 0.0
                           ? Vec3(bd.drive_velocity_m_per_s.normalized())
                           : Vec3::UnitZ();
      std::vector<Index> order(lat.positions_m.size());
      for (Index i = 0; i < order.size(); ++i) order[i] = i;
      std::stable_sort(order.begin(), order.end(), [&](Index a, Index b) {
        return (R * lat.positions_m[a]).dot(dir) < (R * lat.positions_m[b]).dot(dir);
      });
      const auto count = static_cast<std::size_t>(
          std::ceil(std::min(1.0, bd.drive_handle_fraction) * static_cast<double>(order.size())));
      for (std::size_t k = 0; k < count; ++k) driven[order[k]] = 1;
    }
    model_.drive_release_tick.push_back(
        std::isfinite(bd.drive_duration_s)
            ? static_cast<std::uint64_t>(std::llround(std::max(0.0, bd.drive_duration_s) / scene.dt_s))
            : std::numeric_limits<std::uint64_t>::max());
    model_.tool_of_body.push_back(-1);
    if (bd.tool.enabled && !lat.positions_m.empty()) {
      // The handle: the masses highest along +z of the body frame (ties by index).
      std::vector<Index> order(lat.positions_m.size());
      for (Index i = 0; i < order.size(); ++i) order[i] = i;
      std::stable_sort(order.begin(), order.end(), [&](Index a, Index b) {
        return lat.positions_m[a].z() > lat.positions_m[b].z();
      });
      const auto count = std::max<std::size_t>(
          1, static_cast<std::size_t>(std::ceil(std::min(1.0, bd.tool.handle_fraction) *
                                                static_cast<double>(order.size()))));
      Model::Tool tool;
      tool.body = body_index;
      for (std::size_t k = 0; k < count; ++k) {
        tool.handle.push_back(info.first_mass + order[k]);
        tool.handle_offset_m.push_back(lat.positions_m[order[k]]);
      }
      tool.k_per_mass = bd.tool.stiffness_n_per_m / static_cast<double>(count);
      tool.c_per_mass = bd.tool.damping_ns_per_m / static_cast<double>(count);
      model_.tool_of_body.back() = static_cast<std::int32_t>(model_.tools.size());
      model_.tools.push_back(std::move(tool));
      state_.tool_target_position_m.push_back(bd.position_m);
      state_.tool_previous_position_m.push_back(bd.position_m);
      state_.tool_target_orientation.push_back(bd.orientation.normalized());
      state_.tool_previous_orientation.push_back(bd.orientation.normalized());
    }
    for (std::size_t m = 0; m < lat.positions_m.size(); ++m) {
      const Vec3& p = lat.positions_m[m];
      const Vec3 rel = R * p;
      model_.mass_kg.push_back(bd.material.mass_kg);
      model_.inv_mass.push_back(1.0 / bd.material.mass_kg);
      model_.driven.push_back(driven[m]);
      model_.body_of_mass.push_back(body_index);
      state_.position_m.push_back(bd.position_m + rel);
      state_.velocity_m_per_s.push_back(driven[m] ? bd.drive_velocity_m_per_s
                                                  : Vec3(bd.velocity_m_per_s +
                                                         bd.angular_velocity_rad_per_s.cross(rel)));
    }
    const SpringParams params{bd.spacing_m, bd.material.k1_n_per_m, bd.material.k2_n_per_m,
                              bd.material.break_ratio};
    for (const LatticeSpring& s : lat.springs) {
      model_.spring_a.push_back(info.first_mass + s.a);
      model_.spring_b.push_back(info.first_mass + s.b);
      model_.spring_params.push_back(params);
      model_.spring_gamma.push_back(bd.material.gamma_ns_per_m);
      model_.spring_initial_yield_ratio.push_back(bd.material.yield_ratio);
      state_.spring_yield_ratio.push_back(bd.material.yield_ratio);
      state_.spring_plastic_m.push_back(0.0);
      state_.spring_connected.push_back(1);
      state_.spring_loading.push_back(0);
    }
  }
  const Index n = model_.mass_count();
  const Index ns = model_.spring_count();
  model_.contact_distance_m =
      std::isfinite(min_spacing) ? scene.contact.distance_ratio * min_spacing : 0.0;
  model_.tool_contact_distance_m =
      std::isfinite(min_spacing) ? scene.contact.tool_distance_ratio * min_spacing : 0.0;

  // Adjacency in CSR form.
  model_.adj_offset.assign(n + 1, 0);
  for (Index s = 0; s < ns; ++s) {
    ++model_.adj_offset[model_.spring_a[s] + 1];
    ++model_.adj_offset[model_.spring_b[s] + 1];
  }
  for (Index i = 0; i < n; ++i) model_.adj_offset[i + 1] += model_.adj_offset[i];
  model_.adj_mass.resize(model_.adj_offset[n]);
  model_.adj_spring.resize(model_.adj_offset[n]);
  {
    std::vector<Index> fill(model_.adj_offset.begin(), model_.adj_offset.end() - 1);
    for (Index s = 0; s < ns; ++s) {
      const Index a = model_.spring_a[s], b = model_.spring_b[s];
      model_.adj_mass[fill[a]] = b;
      model_.adj_spring[fill[a]++] = s;
      model_.adj_mass[fill[b]] = a;
      model_.adj_spring[fill[b]++] = s;
    }
  }

  state_.solver_warm_start.assign(n, Vec3::Zero());
  force_.assign(n, Vec3::Zero());
  rhs_ = dv_ = r_ = z_ = p_ = ap_ = force_;
  precond_.assign(n, Mat3::Identity());
  diag_extra_.assign(n, 0.0);
  for (const Model::Tool& t : model_.tools) {
    for (Index i : t.handle) diag_extra_[i] = scene.dt_s * t.c_per_mass + scene.dt_s * scene.dt_s * t.k_per_mass;
  }
  tool_wrench_.assign(model_.tools.size(), ToolWrench{});
  const std::size_t pair_capacity =
      static_cast<std::size_t>(std::max(1, scene.contact.max_pairs_per_mass)) * n + 16;
  tool_pairs_.resize(model_.tools.empty() ? 0 : pair_capacity);
  blocks_.assign(ns + tool_pairs_.size(), SpringBlock{0, 0, Vec3::Zero(), 0.0, 0.0});
  geo_blocks_.assign(ns, SpringBlock{0, 0, Vec3::Zero(), 0.0, 0.0});
  mass_spring_count_.assign(n, 0);
  for (Index i = 0; i < n; ++i) {
    mass_spring_count_[i] = static_cast<std::uint8_t>(model_.adj_offset[i + 1] - model_.adj_offset[i]);
  }
  broken_events_.assign(ns, 0);
  fragment_root_.assign(n, 0);
  fragment_size_.assign(n, 0);
  body_fragments_.assign(model_.bodies.size(), 0);
  body_largest_fragment_.assign(model_.bodies.size(), 0);
  body_debris_.assign(model_.bodies.size(), 0);

  cand_mass_.assign(n, 0);
  cand_pos_.assign(n, Vec3::Zero());
  cand_bucket_.assign(n, 0);
  const std::uint32_t buckets = next_pow2(std::max<std::uint32_t>(64, 2 * n));
  bucket_mask_ = buckets - 1;
  bucket_start_.assign(buckets + 1, 0);
  bucket_fill_.assign(buckets, 0);
  bucket_entries_.assign(n, 0);
  pairs_.resize(pair_capacity);
  in_contact_.assign(n, 0);

  free_dof_.assign(n, 1.0);
  inv_mass_eff_ = model_.inv_mass;
  body_held_.assign(model_.bodies.size(), 0);
  refresh_drives();
  update_fragments();
}

// Which masses a drive holds at the current tick (a drive lets go at its release tick).
void World::refresh_drives() {
  const Index n = model_.mass_count();
  for (Index i = 0; i < n; ++i) {
    const Index b = model_.body_of_mass[i];
    const bool held = model_.driven[i] && state_.tick < model_.drive_release_tick[b];
    free_dof_[i] = held ? 0.0 : 1.0;
    inv_mass_eff_[i] = held ? 0.0 : model_.inv_mass[i];
  }
  has_driven_ = !model_.tools.empty();
  for (std::size_t b = 0; b < model_.bodies.size(); ++b) {
    const BodyInfo& body = model_.bodies[b];
    bool held = model_.tool_of_body[b] >= 0;
    for (Index i = body.first_mass; i < body.first_mass + body.mass_count && !held; ++i) {
      held = free_dof_[i] == 0.0;
    }
    body_held_[b] = held ? 1 : 0;
    has_driven_ = has_driven_ || held;
  }
}

void World::set_state(const State& s) {
  const Index n = model_.mass_count(), ns = model_.spring_count();
  if (s.position_m.size() != n || s.velocity_m_per_s.size() != n ||
      s.solver_warm_start.size() != n || s.spring_yield_ratio.size() != ns ||
      s.spring_plastic_m.size() != ns || s.spring_connected.size() != ns ||
      s.spring_loading.size() != ns || s.tool_target_position_m.size() != model_.tools.size() ||
      s.tool_previous_position_m.size() != model_.tools.size() ||
      s.tool_target_orientation.size() != model_.tools.size() ||
      s.tool_previous_orientation.size() != model_.tools.size()) {
    throw std::invalid_argument("state does not match the model's sizes");
  }
  state_ = s;
  // Tool contact pairs carry from one contact phase to the next solve; for a restored state they
  // are found again in its first step (that step has no tool contact springs).
  tool_pair_count_ = 0;
  refresh_drives();
  for (Index i = 0; i < n; ++i) {
    std::uint8_t c = 0;
    for (Index e = model_.adj_offset[i]; e < model_.adj_offset[i + 1]; ++e) {
      c += state_.spring_connected[model_.adj_spring[e]];
    }
    mass_spring_count_[i] = c;
  }
  update_fragments();
}

void World::set_tool_target(Index tool, const Vec3& position_m, const Quat& orientation) {
  state_.tool_target_position_m[tool] = position_m;
  state_.tool_target_orientation[tool] = orientation;
}

void World::step() {
  const auto t_start = Clock::now();
  if (model_.mass_count() == 0) {  // an empty scene: only time passes
    ++state_.tick;
    profile_ = StepProfile{};
    return;
  }
  profile_ = StepProfile{};
  broken_event_count_ = 0;
  for (ToolWrench& w : tool_wrench_) w.contacts = 0;

  auto t = Clock::now();
  assemble();
  profile_.forces_us = micros_since(t);

  t = Clock::now();
  solve();
  profile_.solve_us = micros_since(t);

  t = Clock::now();
  integrate();
  profile_.integrate_us = micros_since(t);

  t = Clock::now();
  if (model_.floor.enabled) collide_floor();
  if (model_.contact_enabled) collide_masses();
  profile_.contact_us = micros_since(t);

  t = Clock::now();
  update_springs();
  profile_.plasticity_us = micros_since(t);

  t = Clock::now();
  if (broken_event_count_ > 0) update_fragments();
  profile_.fragments_us = micros_since(t);

  compute_tool_wrenches();
  for (std::size_t k = 0; k < model_.tools.size(); ++k) {
    state_.tool_previous_position_m[k] = state_.tool_target_position_m[k];
    state_.tool_previous_orientation[k] = state_.tool_target_orientation[k];
  }
  ++state_.tick;
  for (const std::uint64_t release : model_.drive_release_tick) {
    if (release == state_.tick) {
      refresh_drives();
      break;
    }
  }
  profile_.total_us = micros_since(t_start);
}

// Forces at the start of the step, the right-hand side of the linearized implicit Euler system
//   (M - h df/dv - h^2 df/dx) dv = h (f + h df/dx v)
// and the per-spring blocks of its matrix A, stored as alpha u u^T + beta I.
void World::assemble() {
  const double h = model_.dt_s;
  const Index n = model_.mass_count();
  const Index ns = model_.spring_count();
  const auto& x = state_.position_m;
  const auto& v = state_.velocity_m_per_s;

  for (Index i = 0; i < n; ++i) {
    force_[i] = model_.mass_kg[i] * model_.gravity_m_per_s2;
    rhs_[i].setZero();
  }
  std::size_t nb = 0, ng = 0;
  for (Index s = 0; s < ns; ++s) {
    if (!state_.spring_connected[s]) continue;
    const Index a = model_.spring_a[s], b = model_.spring_b[s];
    const Vec3 d = x[b] - x[a];
    const double l = d.norm();
    if (l < kMinSpringLength) continue;
    const Vec3 u = d / l;
    const Vec3 dvel = v[b] - v[a];
    const double rate = u.dot(dvel);
    const SpringState ss{state_.spring_yield_ratio[s], state_.spring_plastic_m[s], true};
    const ElasticForce ef = elastic_force(model_.spring_params[s], ss, l);
    double kt = ef.tangent_n_per_m;
    if (state_.spring_loading[s] && rate > 0.0) kt = model_.spring_params[s].k2;
    const double gamma = model_.spring_gamma[s];
    const double tension = ef.tension_n + gamma * rate;
    force_[a] += tension * u;
    force_[b] -= tension * u;

    // Stiffness: kt u u^T along the spring, plus the geometric term (f/l)(I - u u^T) across it
    // while in tension (dropped in compression, where it would make A indefinite).
    const double g = ef.tension_n > 0.0 ? ef.tension_n / l : 0.0;
    const Vec3 kv = ((kt - g) * rate) * u + g * dvel;  // (df_a/dx_b) (v_b - v_a)
    rhs_[a] += (h * h) * kv;
    rhs_[b] -= (h * h) * kv;

    const SpringBlock block{a, b, u, h * gamma + h * h * (kt - g), h * h * g};
    if (g > 0.0) {
      geo_blocks_[ng++] = block;
    } else {
      blocks_[nb++] = block;
    }
  }
  // Tool contacts: compression-only springs between the pairs found in the last contact phase
  // (no adhesion: a pulling force is dropped).
  const double dc = model_.tool_contact_distance_m;
  for (std::size_t k = 0; k < tool_pair_count_; ++k) {
    const Index a = tool_pairs_[k].a, b = tool_pairs_[k].b;
    const Vec3 d = x[b] - x[a];
    const double l = d.norm();
    if (l >= dc || l < kMinSpringLength) continue;
    const Vec3 u = d / l;
    const Vec3 dvel = v[b] - v[a];
    const double rate = u.dot(dvel);
    const double tension = std::min(0.0, model_.tool_contact_k * (l - dc) + model_.tool_contact_c * rate);
    force_[a] += tension * u;
    force_[b] -= tension * u;
    const Vec3 kv = (model_.tool_contact_k * rate) * u;
    rhs_[a] += (h * h) * kv;
    rhs_[b] -= (h * h) * kv;
    blocks_[nb++] = SpringBlock{a, b, u, h * model_.tool_contact_c + h * h * model_.tool_contact_k, 0.0};
    for (const Index m : {a, b}) {
      const std::int32_t t = model_.tool_of_body[model_.body_of_mass[m]];
      if (t >= 0) ++tool_wrench_[static_cast<std::size_t>(t)].contacts;
    }
  }
  block_count_ = nb;
  geo_block_count_ = ng;
  // Tool couplings: a spring-damper from each handle mass to where the commanded pose puts it,
  // moving with the commanded velocity (the pose's change over this step).
  for (std::size_t k = 0; k < model_.tools.size(); ++k) {
    const Model::Tool& tool = model_.tools[k];
    const CommandedPose pose(state_, k, h);
    for (std::size_t m = 0; m < tool.handle.size(); ++m) {
      const Index i = tool.handle[m];
      const Vec3 target = pose.pos + pose.arm(tool.handle_offset_m[m]);
      const Vec3 target_v = pose.velocity(tool.handle_offset_m[m], target);
      force_[i] += tool.k_per_mass * (target - x[i]) + tool.c_per_mass * (target_v - v[i]);
      rhs_[i] -= (h * h * tool.k_per_mass) * v[i];  // h * (df/dx) v with df/dx = -k I
    }
  }

  // Driven masses are Dirichlet rows: their velocity change is zero (filtered PCG).
  for (Index i = 0; i < n; ++i) rhs_[i] = free_dof_[i] * (rhs_[i] + h * force_[i]);
}

// The CG's hot loop, written on raw doubles: Eigen's 3-vectors cost about twice the instructions
// here (partial SSE packets, measured with callgrind).
void World::apply_A(const std::vector<Vec3>& p, std::vector<Vec3>& out) const {
  const Index n = model_.mass_count();
  const double* P = p.data()->data();
  double* O = out.data()->data();
  for (Index i = 0; i < n; ++i) {
    const double m = model_.mass_kg[i] + diag_extra_[i];
    O[3 * i] = m * P[3 * i];
    O[3 * i + 1] = m * P[3 * i + 1];
    O[3 * i + 2] = m * P[3 * i + 2];
  }
  for (std::size_t k = 0; k < block_count_; ++k) {
    const SpringBlock& s = blocks_[k];
    const std::size_t ia = 3 * static_cast<std::size_t>(s.a), ib = 3 * static_cast<std::size_t>(s.b);
    const double ux = s.u.x(), uy = s.u.y(), uz = s.u.z();
    const double q =
        s.alpha * (ux * (P[ia] - P[ib]) + uy * (P[ia + 1] - P[ib + 1]) + uz * (P[ia + 2] - P[ib + 2]));
    const double tx = q * ux, ty = q * uy, tz = q * uz;
    O[ia] += tx;
    O[ia + 1] += ty;
    O[ia + 2] += tz;
    O[ib] -= tx;
    O[ib + 1] -= ty;
    O[ib + 2] -= tz;
  }
  for (std::size_t k = 0; k < geo_block_count_; ++k) {
    const SpringBlock& s = geo_blocks_[k];
    const std::size_t ia = 3 * static_cast<std::size_t>(s.a), ib = 3 * static_cast<std::size_t>(s.b);
    const double dx = P[ia] - P[ib], dy = P[ia + 1] - P[ib + 1], dz = P[ia + 2] - P[ib + 2];
    const double ux = s.u.x(), uy = s.u.y(), uz = s.u.z();
    const double q = s.alpha * (ux * dx + uy * dy + uz * dz);
    const double tx = q * ux + s.beta * dx, ty = q * uy + s.beta * dy, tz = q * uz + s.beta * dz;
    O[ia] += tx;
    O[ia + 1] += ty;
    O[ia + 2] += tz;
    O[ib] -= tx;
    O[ib + 1] -= ty;
    O[ib + 2] -= tz;
  }
  if (has_driven_) {
    for (Index i = 0; i < n; ++i) {
      const double f = free_dof_[i];
      O[3 * i] *= f;
      O[3 * i + 1] *= f;
      O[3 * i + 2] *= f;
    }
  }
}

namespace {
double dot_all(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  const double* A = a.data()->data();
  const double* B = b.data()->data();
  double s = 0.0;
  for (std::size_t k = 0; k < 3 * a.size(); ++k) s += A[k] * B[k];
  return s;
}
}  // namespace

// Block-Jacobi preconditioned conjugate gradients, warm-started from the last step's dv and
// capped at solver.max_iterations, then a correction of each body's mean residual (the rigid
// translation mode, on which A acts as M) so that linear momentum is kept to rounding.
void World::solve() {
  const Index n = model_.mass_count();

  for (Index i = 0; i < n; ++i) precond_[i] = (model_.mass_kg[i] + diag_extra_[i]) * Mat3::Identity();
  auto add_block = [this](const SpringBlock& s) {
    Mat3 B = s.alpha * (s.u * s.u.transpose());
    B.diagonal().array() += s.beta;
    precond_[s.a] += B;
    precond_[s.b] += B;
  };
  for (std::size_t k = 0; k < block_count_; ++k) add_block(blocks_[k]);
  for (std::size_t k = 0; k < geo_block_count_; ++k) add_block(geo_blocks_[k]);
  for (Index i = 0; i < n; ++i) precond_[i] = free_dof_[i] * precond_[i].inverse().eval();

  std::vector<Vec3>& x = dv_;
  for (Index i = 0; i < n; ++i) x[i] = free_dof_[i] * state_.solver_warm_start[i];
  apply_A(x, ap_);
  for (Index i = 0; i < n; ++i) r_[i] = rhs_[i] - ap_[i];  // zero on driven rows

  const double bnorm2 = dot_all(rhs_, rhs_);
  // An absolute floor: a residual momentum of 1e-15 kg m/s per mass is far below anything the
  // step resolves, and stops CG from chasing rounding when the right-hand side is near zero.
  const double abs_floor2 = 1e-30 * static_cast<double>(n);
  const double tol2 = std::max(model_.solver.tolerance * model_.solver.tolerance * bnorm2, abs_floor2);

  double rz = 0.0, rr = 0.0;
  for (Index i = 0; i < n; ++i) {
    z_[i] = precond_[i] * r_[i];
    p_[i] = z_[i];
    rz += r_[i].dot(z_[i]);
    rr += r_[i].squaredNorm();
  }
  int it = 0;
  while (it < model_.solver.max_iterations && rr > tol2) {
    apply_A(p_, ap_);
    const double pap = dot_all(p_, ap_);
    if (!(pap > 0.0)) break;
    const double alpha = rz / pap;
    double rz_new = 0.0;
    rr = 0.0;
    double* X = x.data()->data();
    double* R = r_.data()->data();
    double* Z = z_.data()->data();
    double* Pp = p_.data()->data();
    const double* AP = ap_.data()->data();
    for (Index i = 0; i < n; ++i) {
      const std::size_t o = 3 * static_cast<std::size_t>(i);
      X[o] += alpha * Pp[o];
      X[o + 1] += alpha * Pp[o + 1];
      X[o + 2] += alpha * Pp[o + 2];
      R[o] -= alpha * AP[o];
      R[o + 1] -= alpha * AP[o + 1];
      R[o + 2] -= alpha * AP[o + 2];
      const Mat3& M = precond_[i];  // column-major
      const double r0 = R[o], r1 = R[o + 1], r2 = R[o + 2];
      const double z0 = M(0, 0) * r0 + M(0, 1) * r1 + M(0, 2) * r2;
      const double z1 = M(1, 0) * r0 + M(1, 1) * r1 + M(1, 2) * r2;
      const double z2 = M(2, 0) * r0 + M(2, 1) * r1 + M(2, 2) * r2;
      Z[o] = z0;
      Z[o + 1] = z1;
      Z[o + 2] = z2;
      rz_new += r0 * z0 + r1 * z1 + r2 * z2;
      rr += r0 * r0 + r1 * r1 + r2 * r2;
    }
    const double beta = rz_new / rz;
    rz = rz_new;
    for (std::size_t k = 0; k < 3 * static_cast<std::size_t>(n); ++k) Pp[k] = Z[k] + beta * Pp[k];
    ++it;
  }
  profile_.cg_iterations = it;
  profile_.cg_relative_residual = bnorm2 > 0.0 ? std::sqrt(rr / bnorm2) : 0.0;

  for (std::size_t bi = 0; bi < model_.bodies.size(); ++bi) {
    // With a drive or a tool coupling A no longer acts as M on a translation; the drive or the
    // coupling sets the momentum anyway.
    if (body_held_[bi]) continue;
    const BodyInfo& body = model_.bodies[bi];
    Vec3 rsum = Vec3::Zero();
    double msum = 0.0;
    for (Index i = body.first_mass; i < body.first_mass + body.mass_count; ++i) {
      rsum += r_[i];
      msum += model_.mass_kg[i];
    }
    if (msum <= 0.0) continue;
    const Vec3 c = rsum / msum;
    for (Index i = body.first_mass; i < body.first_mass + body.mass_count; ++i) x[i] += c;
  }
}

void World::integrate() {
  const double h = model_.dt_s;
  const Index n = model_.mass_count();
  for (Index i = 0; i < n; ++i) {
    state_.velocity_m_per_s[i] += dv_[i];
    state_.position_m[i] += h * state_.velocity_m_per_s[i];
    state_.solver_warm_start[i] = dv_[i];
  }
}

// A perfectly elastic floor: a mass below the plane is put back on it and its normal velocity,
// if it points into the floor, is reversed.
void World::collide_floor() {
  const double zf = model_.floor.height_m;
  const Index n = model_.mass_count();
  Index hits = 0;
  for (Index i = 0; i < n; ++i) {
    Vec3& x = state_.position_m[i];
    if (x.z() >= zf || free_dof_[i] == 0.0) continue;
    x.z() = zf;
    Vec3& v = state_.velocity_m_per_s[i];
    if (v.z() < 0.0) v.z() = -v.z();
    ++hits;
  }
  profile_.floor_contacts = hits;
}

// Mass-mass contact (MODEL.md, "Contact"): surface masses not joined by a spring, closer than
// d_c; closest pair first, each mass in one contact at most; a perfectly elastic exchange of the
// normal velocity and the distance put back to d_c.
void World::collide_masses() {
  const double dc = model_.contact_distance_m;
  if (!(dc > 0.0)) return;
  // A mass passing exactly through a face's centroid is exactly d_c from the face's three masses;
  // a relative tolerance keeps that grazing case a contact despite rounding.
  const double dc2 = dc * dc * (1.0 + 1e-9);
  const bool has_tools = !model_.tools.empty();
  const double dt_c = model_.tool_contact_distance_m;
  const double dt2 = dt_c * dt_c * (1.0 + 1e-9);
  const double reach = has_tools ? std::max(dc, dt_c) : dc;
  const double reach2 = reach * reach * (1.0 + 1e-9);
  // Cells of edge 2 r (r: the largest contact distance): the ball of radius r around a mass
  // overlaps at most 2 cells per axis, so 8 cells hold every mass that can touch it.
  const double inv_cell = 1.0 / (2.0 * reach);
  const Index n = model_.mass_count();
  const auto& x = state_.position_m;

  Index nc = 0;
  for (Index i = 0; i < n; ++i) {
    const std::uint8_t c = mass_spring_count_[i];
    if (c == 0 || c >= 12) continue;
    cand_mass_[nc] = i;
    cand_pos_[nc] = x[i];
    const std::array<std::int32_t, 3> cell{static_cast<std::int32_t>(std::floor(x[i].x() * inv_cell)),
                                           static_cast<std::int32_t>(std::floor(x[i].y() * inv_cell)),
                                           static_cast<std::int32_t>(std::floor(x[i].z() * inv_cell))};
    cand_bucket_[nc] = cell_hash(cell) & bucket_mask_;
    ++nc;
  }
  profile_.contact_candidates = nc;

  // Counting sort of the candidates into hash buckets (in ascending candidate order).
  const std::uint32_t nb = bucket_mask_ + 1;
  std::fill(bucket_start_.begin(), bucket_start_.end(), 0);
  for (Index c = 0; c < nc; ++c) ++bucket_start_[cand_bucket_[c] + 1];
  for (std::uint32_t k = 0; k < nb; ++k) bucket_start_[k + 1] += bucket_start_[k];
  std::copy(bucket_start_.begin(), bucket_start_.end() - 1, bucket_fill_.begin());
  for (Index c = 0; c < nc; ++c) bucket_entries_[bucket_fill_[cand_bucket_[c]]++] = c;

  tool_pair_count_ = 0;
  // Narrow phase. A pair is taken from its lower candidate; two of the 8 cells may share a bucket,
  // so a pair can be found twice: duplicates are dropped after the sort.
  std::size_t np = 0;
  Index overflow = 0;
  for (Index c = 0; c < nc; ++c) {
    const Vec3 pi = cand_pos_[c];
    const Index i = cand_mass_[c];
    const std::int32_t x0 = static_cast<std::int32_t>(std::floor((pi.x() - reach) * inv_cell));
    const std::int32_t y0 = static_cast<std::int32_t>(std::floor((pi.y() - reach) * inv_cell));
    const std::int32_t z0 = static_cast<std::int32_t>(std::floor((pi.z() - reach) * inv_cell));
    for (std::int32_t k = 0; k < 8; ++k) {
      const std::array<std::int32_t, 3> cell{x0 + (k & 1), y0 + ((k >> 1) & 1), z0 + ((k >> 2) & 1)};
      const std::uint32_t bk = cell_hash(cell) & bucket_mask_;
      for (Index e = bucket_start_[bk]; e < bucket_start_[bk + 1]; ++e) {
        const Index o = bucket_entries_[e];
        if (o <= c) continue;
        const double d2 = (cand_pos_[o] - pi).squaredNorm();
        if (d2 > reach2) continue;
        const Index j = cand_mass_[o];
        bool joined = false;
        for (Index q = model_.adj_offset[i]; q < model_.adj_offset[i + 1]; ++q) {
          if (model_.adj_mass[q] == j && state_.spring_connected[model_.adj_spring[q]]) {
            joined = true;
            break;
          }
        }
        if (joined) continue;
        if (has_tools && (model_.tool_of_body[model_.body_of_mass[i]] >= 0 ||
                          model_.tool_of_body[model_.body_of_mass[j]] >= 0)) {
          if (d2 > dt2) continue;
          if (tool_pair_count_ < tool_pairs_.size()) {
            tool_pairs_[tool_pair_count_++] = {d2, std::min(i, j), std::max(i, j)};
          } else {
            ++overflow;
          }
          continue;
        }
        if (d2 > dc2) continue;
        if (np < pairs_.size()) {
          pairs_[np++] = {d2, i, j};
        } else {
          ++overflow;
        }
      }
    }
  }
  if (tool_pair_count_ > 1) {
    // Drop the duplicates a shared bucket can produce; keep a fixed order for the solve.
    const auto first = tool_pairs_.begin();
    const auto last = first + static_cast<std::ptrdiff_t>(tool_pair_count_);
    std::sort(first, last, [](const ContactPair& p, const ContactPair& q) {
      return p.a != q.a ? p.a < q.a : p.b < q.b;
    });
    tool_pair_count_ = static_cast<std::size_t>(
        std::unique(first, last, [](const ContactPair& p, const ContactPair& q) {
          return p.a == q.a && p.b == q.b;
        }) - first);
  }
  profile_.contact_pairs = static_cast<Index>(np);
  profile_.contact_overflow = overflow;
  if (np == 0) return;

  std::sort(pairs_.begin(), pairs_.begin() + static_cast<std::ptrdiff_t>(np),
            [](const ContactPair& p, const ContactPair& q) {
              if (p.dist2 != q.dist2) return p.dist2 < q.dist2;
              return p.a != q.a ? p.a < q.a : p.b < q.b;
            });

  Index resolved = 0;
  for (std::size_t k = 0; k < np; ++k) {
    const ContactPair& cp = pairs_[k];
    if (in_contact_[cp.a] || in_contact_[cp.b]) continue;  // also drops duplicates
    in_contact_[cp.a] = in_contact_[cp.b] = 1;
    ++resolved;
    Vec3& xa = state_.position_m[cp.a];
    Vec3& xb = state_.position_m[cp.b];
    Vec3& va = state_.velocity_m_per_s[cp.a];
    Vec3& vb = state_.velocity_m_per_s[cp.b];
    // Inverse masses: a driven mass is kinematic (inverse mass 0).
    const double wa = inv_mass_eff_[cp.a], wb = inv_mass_eff_[cp.b];
    if (wa + wb == 0.0) continue;
    const double d = std::sqrt(cp.dist2);
    Vec3 nrm;
    if (d > 1e-12 * dc) {
      nrm = (xb - xa) / d;
    } else {
      // Coincident masses: separate along their relative velocity, or along z when at rest.
      const Vec3 rel = vb - va;
      nrm = rel.norm() > 0.0 ? Vec3(-rel / rel.norm()) : Vec3::UnitZ();
    }
    const double vn = (vb - va).dot(nrm);
    if (vn < 0.0) {
      const double j = -2.0 * vn / (wa + wb);
      va -= (j * wa) * nrm;
      vb += (j * wb) * nrm;
    }
    const double push = dc - d;
    if (push > 0.0) {
      xa -= (push * wa / (wa + wb)) * nrm;
      xb += (push * wb / (wa + wb)) * nrm;
    }
  }
  profile_.contacts = resolved;
  for (std::size_t k = 0; k < np; ++k) in_contact_[pairs_[k].a] = in_contact_[pairs_[k].b] = 0;
}

void World::update_springs() {
  const Index ns = model_.spring_count();
  const auto& x = state_.position_m;
  Index yielded = 0;
  for (Index s = 0; s < ns; ++s) {
    if (!state_.spring_connected[s]) continue;
    const Index a = model_.spring_a[s], b = model_.spring_b[s];
    const double l = (x[b] - x[a]).norm();
    SpringState ss{state_.spring_yield_ratio[s], state_.spring_plastic_m[s], true};
    const SpringEvent ev = update_spring_state(model_.spring_params[s], ss, l);
    state_.spring_yield_ratio[s] = ss.yield_ratio;
    state_.spring_plastic_m[s] = ss.plastic_m;
    state_.spring_loading[s] = ev == SpringEvent::kYielded ? 1 : 0;
    if (ev == SpringEvent::kYielded) ++yielded;
    if (ev == SpringEvent::kBroke) {
      state_.spring_connected[s] = 0;
      --mass_spring_count_[a];
      --mass_spring_count_[b];
      broken_events_[broken_event_count_++] = s;
    }
  }
  profile_.springs_yielded = yielded;
  profile_.springs_broken = static_cast<Index>(broken_event_count_);
}

// Connected components by union-find over the connected springs; a root is always the smallest
// mass index of its component, so labels do not depend on the order of unions.
void World::update_fragments() {
  const Index n = model_.mass_count();
  const Index ns = model_.spring_count();
  auto& parent = fragment_root_;
  for (Index i = 0; i < n; ++i) parent[i] = i;
  auto find = [&parent](Index i) {
    while (parent[i] != i) {
      parent[i] = parent[parent[i]];
      i = parent[i];
    }
    return i;
  };
  for (Index s = 0; s < ns; ++s) {
    if (!state_.spring_connected[s]) continue;
    const Index ra = find(model_.spring_a[s]), rb = find(model_.spring_b[s]);
    if (ra == rb) continue;
    if (ra < rb) parent[rb] = ra; else parent[ra] = rb;
  }
  for (Index i = 0; i < n; ++i) {
    parent[i] = find(i);
    fragment_size_[i] = 0;
  }
  for (Index i = 0; i < n; ++i) ++fragment_size_[parent[i]];
  for (std::size_t b = 0; b < model_.bodies.size(); ++b) {
    const BodyInfo& body = model_.bodies[b];
    Index count = 0, largest = 0, debris = 0;
    for (Index i = body.first_mass; i < body.first_mass + body.mass_count; ++i) {
      if (parent[i] != i) continue;
      ++count;
      largest = std::max(largest, fragment_size_[i]);
      if (fragment_size_[i] == 1) ++debris;
    }
    body_fragments_[b] = count;
    body_largest_fragment_[b] = largest;
    body_debris_[b] = debris;
  }
}

void World::compute_tool_wrenches() {
  const double h = model_.dt_s;
  for (std::size_t k = 0; k < model_.tools.size(); ++k) {
    const Model::Tool& tool = model_.tools[k];
    const CommandedPose pose(state_, k, h);
    ToolWrench w;
    w.contacts = tool_wrench_[k].contacts;
    for (std::size_t m = 0; m < tool.handle.size(); ++m) {
      const Index i = tool.handle[m];
      const Vec3 arm = pose.arm(tool.handle_offset_m[m]);
      const Vec3 target = pose.pos + arm;
      const Vec3 target_v = pose.velocity(tool.handle_offset_m[m], target);
      // The reaction on the device: the coupling pulls the device toward the tool.
      const Vec3 f = tool.k_per_mass * (state_.position_m[i] - target) +
                     tool.c_per_mass * (state_.velocity_m_per_s[i] - target_v);
      w.force_n += f;
      w.torque_nm += arm.cross(f);
    }
    tool_wrench_[k] = w;
  }
}

BodyStats World::body_stats(Index b) const {
  const BodyInfo& body = model_.bodies[b];
  BodyStats st;
  st.masses = body.mass_count;
  st.springs = body.spring_count;
  for (Index s = body.first_spring; s < body.first_spring + body.spring_count; ++s) {
    if (!state_.spring_connected[s]) ++st.broken;
    if (state_.spring_yield_ratio[s] > model_.spring_initial_yield_ratio[s]) ++st.yielded;
  }
  double m = 0.0;
  st.bounds_min_m = Vec3::Constant(std::numeric_limits<double>::infinity());
  st.bounds_max_m = -st.bounds_min_m;
  for (Index i = body.first_mass; i < body.first_mass + body.mass_count; ++i) {
    const Vec3& x = state_.position_m[i];
    st.center_of_mass_m += model_.mass_kg[i] * x;
    st.velocity_m_per_s += model_.mass_kg[i] * state_.velocity_m_per_s[i];
    st.bounds_min_m = st.bounds_min_m.cwiseMin(x);
    st.bounds_max_m = st.bounds_max_m.cwiseMax(x);
    m += model_.mass_kg[i];
  }
  if (m > 0.0) {
    st.center_of_mass_m /= m;
    st.velocity_m_per_s /= m;
  }
  st.fragments = body_fragments_[b];
  st.debris = body_debris_[b];
  st.largest_fragment = body_largest_fragment_[b];
  st.broken_fraction = st.springs ? static_cast<double>(st.broken) / st.springs : 0.0;
  st.yielded_fraction = st.springs ? static_cast<double>(st.yielded) / st.springs : 0.0;
  st.largest_fragment_share = st.masses ? static_cast<double>(st.largest_fragment) / st.masses : 0.0;
  st.outcome = classify_outcome(model_.classifier, st.yielded_fraction, st.broken_fraction,
                                st.largest_fragment_share);
  return st;
}

double World::kinetic_energy_j() const {
  double e = 0.0;
  for (Index i = 0; i < model_.mass_count(); ++i) {
    e += 0.5 * model_.mass_kg[i] * state_.velocity_m_per_s[i].squaredNorm();
  }
  return e;
}

double World::elastic_energy_j() const {
  double e = 0.0;
  for (Index s = 0; s < model_.spring_count(); ++s) {
    if (!state_.spring_connected[s]) continue;
    const double l = (state_.position_m[model_.spring_b[s]] - state_.position_m[model_.spring_a[s]]).norm();
    const SpringState ss{state_.spring_yield_ratio[s], state_.spring_plastic_m[s], true};
    e += spring_energy(model_.spring_params[s], ss, l);
  }
  return e;
}

Vec3 World::linear_momentum() const {
  Vec3 p = Vec3::Zero();
  for (Index i = 0; i < model_.mass_count(); ++i) p += model_.mass_kg[i] * state_.velocity_m_per_s[i];
  return p;
}

bool World::all_finite() const {
  for (Index i = 0; i < model_.mass_count(); ++i) {
    if (!state_.position_m[i].allFinite() || !state_.velocity_m_per_s[i].allFinite()) return false;
  }
  return true;
}

}  // namespace kudaku::core
