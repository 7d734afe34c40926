#include "core/world.hpp"

#include <algorithm>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/lattice.hpp"
#include "core/worker_pool.hpp"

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

World::World(const SceneDesc& scene, const WorldOptions& options) : options_(options) {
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
  precond_.assign(n, std::array<double, 6>{});
  diag_extra_.assign(n, 0.0);
  for (const Model::Tool& t : model_.tools) {
    for (Index i : t.handle) diag_extra_[i] = scene.dt_s * t.c_per_mass + scene.dt_s * scene.dt_s * t.k_per_mass;
  }
  diag_mass_.resize(n);
  for (Index i = 0; i < n; ++i) diag_mass_[i] = model_.mass_kg[i] + diag_extra_[i];
  tool_wrench_.assign(model_.tools.size(), ToolWrench{});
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
  in_contact_.assign(n, 0);
  build_partition();
  // Pair capacity: contact.max_pairs_per_mass per mass of each chunk, in one range per chunk.
  const std::size_t per_chunk_pairs =
      static_cast<std::size_t>(std::max(1, scene.contact.max_pairs_per_mass)) * chunk_masses_ + 16;
  pairs_.resize(per_chunk_pairs * std::max<Index>(1, mass_chunks_));
  tool_pairs_.resize(model_.tools.empty() ? 0 : per_chunk_pairs * std::max<Index>(1, mass_chunks_));
  tool_blocks_.assign(tool_pairs_.size(), SpringBlock{});
  cand_chunk_offset_.assign(mass_chunks_ + 1, 0);

  step_threads_ = n >= options_.parallel_min_masses ? std::max(1, options_.threads) : 1;
  pool_ = std::make_unique<WorkerPool>(step_threads_, options_.on_worker_start, options_.worker_spin_us);

  free_dof_.assign(n, 1.0);
  inv_mass_eff_ = model_.inv_mass;
  body_held_.assign(model_.bodies.size(), 0);
  refresh_drives();
  update_fragments();
}

World::~World() = default;
World::World(World&&) noexcept = default;
World& World::operator=(World&&) noexcept = default;

int World::threads() const { return std::max(1, options_.threads); }

// The fixed partition of the parallel phases (see world.hpp): owned springs and cross rows per mass
// chunk, the per-body segments of each chunk.
void World::build_partition() {
  const Index n = model_.mass_count();
  const Index ns = model_.spring_count();
  // At least kMinChunkMasses masses a chunk, and at most kMaxChunks chunks (in multiples of 64
  // masses): larger chunks cut fewer springs (a cut spring costs a cross row in every product).
  // The size depends on the mass count only, never on the thread count.
  const Index per_max = ((n + kMaxChunks - 1) / kMaxChunks + 63) / 64 * 64;
  chunk_masses_ = std::max(kMinChunkMasses, per_max);
  const Index C = chunk_masses_;
  mass_chunks_ = (n + C - 1) / C;
  owned_offset_.assign(mass_chunks_ + 1, 0);
  for (Index s = 0; s < ns; ++s) ++owned_offset_[model_.spring_a[s] / C + 1];
  for (Index c = 0; c < mass_chunks_; ++c) owned_offset_[c + 1] += owned_offset_[c];
  owned_spring_.assign(ns, 0);
  {
    std::vector<Index> fill(owned_offset_.begin(), owned_offset_.end() - 1);
    for (Index s = 0; s < ns; ++s) owned_spring_[fill[model_.spring_a[s] / C]++] = s;
  }
  // Cross rows, numbered in owned order, so each chunk's slots are one range.
  spring_target_.assign(ns, 0);
  cross_offset_.assign(mass_chunks_ + 1, 0);
  Index slots = 0;
  std::vector<std::array<Index, 2>> incoming;  // (b, row)
  for (Index c = 0; c < mass_chunks_; ++c) {
    cross_offset_[c] = n + slots;
    for (Index k = owned_offset_[c]; k < owned_offset_[c + 1]; ++k) {
      const Index s = owned_spring_[k];
      const Index b = model_.spring_b[s];
      if (b / C == c) {
        spring_target_[s] = b;
      } else {
        spring_target_[s] = n + slots;
        incoming.push_back({b, n + slots});
        ++slots;
      }
    }
  }
  cross_offset_[mass_chunks_] = n + slots;
  std::sort(incoming.begin(), incoming.end());
  incoming_offset_.assign(mass_chunks_ + 1, 0);
  incoming_mass_.resize(incoming.size());
  incoming_row_.resize(incoming.size());
  for (std::size_t k = 0; k < incoming.size(); ++k) {
    ++incoming_offset_[incoming[k][0] / C + 1];
    incoming_mass_[k] = incoming[k][0];
    incoming_row_[k] = incoming[k][1];
  }
  for (Index c = 0; c < mass_chunks_; ++c) incoming_offset_[c + 1] += incoming_offset_[c];
  w_.assign(n + slots, Vec3::Zero());
  internal_offset_.assign(mass_chunks_ + 1, 0);
  for (Index c = 0; c < mass_chunks_; ++c) {
    const Index cross = cross_offset_[c + 1] - cross_offset_[c];
    internal_offset_[c + 1] = internal_offset_[c] + (owned_offset_[c + 1] - owned_offset_[c]) - cross;
  }
  blocks_.assign(internal_offset_[mass_chunks_], SpringBlock{});
  cross_blocks_.assign(slots, SpringBlock{});
  cross_acc_.assign(slots, std::array<double, 12>{});
  chunk_plain_end_.assign(mass_chunks_, 0);
  chunk_geo_begin_.assign(mass_chunks_, 0);
  cross_plain_end_.assign(mass_chunks_, 0);
  cross_geo_begin_.assign(mass_chunks_, 0);
  broken_scratch_.assign(ns, 0);
  partial_.assign(std::max<Index>(1, mass_chunks_), Partial{});

  segment_offset_.assign(mass_chunks_ + 1, 0);
  segments_.clear();
  for (Index c = 0; c < mass_chunks_; ++c) {
    segment_offset_[c] = static_cast<Index>(segments_.size());
    const Index m0 = c * C, m1 = std::min(n, m0 + C);
    for (Index i = m0; i < m1;) {
      const Index b = model_.body_of_mass[i];
      const BodyInfo& body = model_.bodies[b];
      const Index e = std::min(m1, body.first_mass + body.mass_count);
      segments_.push_back({b, i, e});
      i = e;
    }
  }
  segment_offset_[mass_chunks_] = static_cast<Index>(segments_.size());
  segment_rsum_.assign(segments_.size(), Vec3::Zero());
  segment_msum_.assign(segments_.size(), 0.0);
  body_correction_.assign(model_.bodies.size(), Vec3::Zero());
  body_corrected_.assign(model_.bodies.size(), 0);
}

// fn(c) for every chunk c < chunk_count; with several threads, thread t takes the contiguous range
// [t count / T, (t + 1) count / T). What a chunk computes does not depend on who computes it.
template <class F>
void World::for_chunks(Index chunk_count, F&& fn) {
  using Fn = std::remove_reference_t<F>;
  const int threads = step_threads_;
  if (threads == 1 || chunk_count < 2) {
    for (Index c = 0; c < chunk_count; ++c) fn(c);
    return;
  }
  struct Ctx {
    Fn* fn;
    Index count;
    int threads;
  } ctx{&fn, chunk_count, threads};
  pool_->run(
      [](void* p, int t) {
        const Ctx& c = *static_cast<const Ctx*>(p);
        const auto T = static_cast<std::uint64_t>(c.threads);
        const auto b = static_cast<Index>(c.count * static_cast<std::uint64_t>(t) / T);
        const auto e = static_cast<Index>(c.count * static_cast<std::uint64_t>(t + 1) / T);
        for (Index k = b; k < e; ++k) (*c.fn)(k);
      },
      &ctx);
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
  integrate();  // with the floor
  profile_.integrate_us = micros_since(t);

  t = Clock::now();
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

// Mass chunk c: its masses' rows start as gravity (force), zero (right-hand side) and their mass
// (the diagonal of A, the preconditioner before inversion); then each owned spring adds its
// tension, its right-hand-side term and its block to the rows of a and b, or, when b lies in
// another chunk, stores b's share in the spring's cross row (added by assemble_masses). The blocks
// are also packed for the CG loop.
void World::assemble_springs(Index c) {
  const double h = model_.dt_s;
  const Index n = model_.mass_count();
  const Vec3* x = state_.position_m.data();
  const Vec3* v = state_.velocity_m_per_s.data();
  const Index m0 = c * chunk_masses_, m1 = std::min(n, m0 + chunk_masses_);
  const Vec3 grav = model_.gravity_m_per_s2;
  for (Index i = m0; i < m1; ++i) {
    force_[i] = model_.mass_kg[i] * grav;
    rhs_[i].setZero();
    const double dm = diag_mass_[i];
    precond_[i] = {dm, 0.0, 0.0, dm, 0.0, dm};
    dv_[i] = free_dof_[i] * state_.solver_warm_start[i];
  }
  std::size_t plain = internal_offset_[c], geo = internal_offset_[c + 1];
  std::size_t cplain = cross_offset_[c] - n, cgeo = cross_offset_[c + 1] - n;
  for (Index k = owned_offset_[c]; k < owned_offset_[c + 1]; ++k) {
    const Index s = owned_spring_[k];
    const Index a = model_.spring_a[s], b = model_.spring_b[s];
    const Index target = spring_target_[s];
    const Vec3 d = x[b] - x[a];
    const double l = state_.spring_connected[s] ? d.norm() : 0.0;
    if (l < kMinSpringLength) {  // broken, or no direction this step
      if (target >= n) {
        cross_acc_[target - n].fill(0.0);
        w_[target].setZero();  // no block writes this row in the solve
      }
      continue;
    }
    const double inv_l = 1.0 / l;
    const Vec3 u = d * inv_l;
    const Vec3 dvel = v[b] - v[a];
    const double rate = u.dot(dvel);
    const SpringState ss{state_.spring_yield_ratio[s], state_.spring_plastic_m[s], true};
    const ElasticForce ef = elastic_force(model_.spring_params[s], ss, l);
    double kt = ef.tangent_n_per_m;
    if (state_.spring_loading[s] && rate > 0.0) kt = model_.spring_params[s].k2;
    const double gamma = model_.spring_gamma[s];
    const double tension = ef.tension_n + gamma * rate;
    const Vec3 fu = tension * u;
    // Stiffness: kt u u^T along the spring, plus the geometric term (f/l)(I - u u^T) across it
    // while in tension (dropped in compression, where it would make A indefinite).
    const double g = ef.tension_n > 0.0 ? ef.tension_n * inv_l : 0.0;
    const Vec3 kv = (h * h) * (((kt - g) * rate) * u + g * dvel);  // h^2 (df_a/dx_b) (v_b - v_a)
    const double alpha = h * gamma + h * h * (kt - g), beta = h * h * g;
    const double ax = alpha * u.x(), ay = alpha * u.y(), az = alpha * u.z();
    const double bxx = ax * u.x() + beta, bxy = ax * u.y(), bxz = ax * u.z();
    const double byy = ay * u.y() + beta, byz = ay * u.z(), bzz = az * u.z() + beta;
    force_[a] += fu;
    rhs_[a] += kv;
    {
      auto& P = precond_[a];
      P[0] += bxx;
      P[1] += bxy;
      P[2] += bxz;
      P[3] += byy;
      P[4] += byz;
      P[5] += bzz;
    }
    const SpringBlock block{3 * a, 3 * b, 3 * target, u.x(), u.y(), u.z(), alpha, beta};
    if (target >= n) {
      cross_acc_[target - n] = {-fu.x(), -fu.y(), -fu.z(), -kv.x(), -kv.y(), -kv.z(),
                                bxx, bxy, bxz, byy, byz, bzz};
      if (g > 0.0) {
        cross_blocks_[--cgeo] = block;
      } else {
        cross_blocks_[cplain++] = block;
      }
    } else {
      force_[b] -= fu;
      rhs_[b] -= kv;
      auto& P = precond_[b];
      P[0] += bxx;
      P[1] += bxy;
      P[2] += bxz;
      P[3] += byy;
      P[4] += byz;
      P[5] += bzz;
      if (g > 0.0) {
        blocks_[--geo] = block;
      } else {
        blocks_[plain++] = block;
      }
    }
  }
  chunk_plain_end_[c] = static_cast<Index>(plain);
  chunk_geo_begin_[c] = static_cast<Index>(geo);
  cross_plain_end_[c] = static_cast<Index>(cplain);
  cross_geo_begin_[c] = static_cast<Index>(cgeo);
}

// Mass chunk c: the cross rows of the springs from other chunks, added in a fixed order.
void World::assemble_masses(Index c) {
  const Index n = model_.mass_count();
  for (Index k = incoming_offset_[c]; k < incoming_offset_[c + 1]; ++k) {
    const Index i = incoming_mass_[k];
    const std::array<double, 12>& q = cross_acc_[incoming_row_[k] - n];
    force_[i] += Vec3(q[0], q[1], q[2]);
    rhs_[i] += Vec3(q[3], q[4], q[5]);
    auto& P = precond_[i];
    for (int j = 0; j < 6; ++j) P[j] += q[6 + j];
  }
}

// Forces at the start of the step, the right-hand side of the linearized implicit Euler system
//   (M - h df/dv - h^2 df/dx) dv = h (f + h df/dx v)
// and the per-spring blocks of its matrix A, stored as alpha u u^T + beta I.
void World::assemble() {
  const double h = model_.dt_s;
  const auto& x = state_.position_m;
  const auto& v = state_.velocity_m_per_s;
  for_chunks(mass_chunks_, [this](Index c) { assemble_springs(c); });
  for_chunks(mass_chunks_, [this](Index c) { assemble_masses(c); });

  // Tool contacts: compression-only springs between the pairs found in the last contact phase
  // (no adhesion: a pulling force is dropped). Few; on the calling thread.
  const double dc = model_.tool_contact_distance_m;
  tool_block_count_ = 0;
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
    const double alpha = h * model_.tool_contact_c + h * h * model_.tool_contact_k;
    tool_blocks_[tool_block_count_++] = SpringBlock{3 * a, 3 * b, 3 * b, u.x(), u.y(), u.z(), alpha, 0.0};
    for (const Index m : {a, b}) {
      auto& P = precond_[m];
      P[0] += alpha * u.x() * u.x();
      P[1] += alpha * u.x() * u.y();
      P[2] += alpha * u.x() * u.z();
      P[3] += alpha * u.y() * u.y();
      P[4] += alpha * u.y() * u.z();
      P[5] += alpha * u.z() * u.z();
      const std::int32_t t = model_.tool_of_body[model_.body_of_mass[m]];
      if (t >= 0) ++tool_wrench_[static_cast<std::size_t>(t)].contacts;
    }
  }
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
}


namespace {
// One spring block of w = A p: t = alpha u (u . (p_a - p_b)) + beta (p_a - p_b), added to row a and
// subtracted from row b (kCross: stored, negated, to b's cross row). SSE2 (every x86-64) handles x
// and y as one pair; the scalar form below performs the same operations in the same order, so
// both give the same bits.
template <bool kGeo, bool kCross>
inline void apply_block(const World::SpringBlockView& s, const double* __restrict P, double* __restrict O) {
  const std::size_t ia = s.a3, ib = s.b3, it = s.t3;
#if defined(__SSE2__)
  const __m128d uxy = _mm_loadu_pd(&s.ux);
  const __m128d dxy = _mm_sub_pd(_mm_loadu_pd(P + ia), _mm_loadu_pd(P + ib));
  const double dz = P[ia + 2] - P[ib + 2];
  const __m128d pr = _mm_mul_pd(uxy, dxy);
  const double q = s.alpha * (_mm_cvtsd_f64(_mm_add_sd(pr, _mm_unpackhi_pd(pr, pr))) + s.uz * dz);
  __m128d txy = _mm_mul_pd(_mm_set1_pd(q), uxy);
  double tz = q * s.uz;
  if constexpr (kGeo) {
    txy = _mm_add_pd(txy, _mm_mul_pd(_mm_set1_pd(s.beta), dxy));
    tz = tz + s.beta * dz;
  }
  _mm_storeu_pd(O + ia, _mm_add_pd(_mm_loadu_pd(O + ia), txy));
  O[ia + 2] += tz;
  if constexpr (kCross) {
    _mm_storeu_pd(O + it, _mm_sub_pd(_mm_setzero_pd(), txy));
    O[it + 2] = 0.0 - tz;
  } else {
    _mm_storeu_pd(O + it, _mm_sub_pd(_mm_loadu_pd(O + it), txy));
    O[it + 2] -= tz;
  }
#else
  const double dx = P[ia] - P[ib], dy = P[ia + 1] - P[ib + 1], dz = P[ia + 2] - P[ib + 2];
  const double q = s.alpha * ((s.ux * dx + s.uy * dy) + s.uz * dz);
  double tx = q * s.ux, ty = q * s.uy, tz = q * s.uz;
  if constexpr (kGeo) {
    tx = tx + s.beta * dx;
    ty = ty + s.beta * dy;
    tz = tz + s.beta * dz;
  }
  O[ia] += tx;
  O[ia + 1] += ty;
  O[ia + 2] += tz;
  if constexpr (kCross) {
    O[it] = 0.0 - tx;
    O[it + 1] = 0.0 - ty;
    O[it + 2] = 0.0 - tz;
  } else {
    O[it] -= tx;
    O[it + 1] -= ty;
    O[it + 2] -= tz;
  }
#endif
}
}  // namespace

// The spring part of w = A p for the blocks owned by mass chunk c: the chunk's mass rows start as
// M p; every owned block adds B (p_a - p_b) to row a and subtracts it from row b, or stores it to
// b's cross row.
void World::matvec_springs(Index c, const double* __restrict P, bool /*first*/) {
  double* __restrict O = w_.data()->data();
  const Index m0 = c * chunk_masses_, m1 = std::min(model_.mass_count(), m0 + chunk_masses_);
  for (Index i = m0; i < m1; ++i) {
    const double m = diag_mass_[i];
    O[3 * i] = m * P[3 * i];
    O[3 * i + 1] = m * P[3 * i + 1];
    O[3 * i + 2] = m * P[3 * i + 2];
  }
  const SpringBlock* B = blocks_.data();
  for (std::size_t k = internal_offset_[c], e = chunk_plain_end_[c]; k < e; ++k) {
    apply_block<false, false>(B[k], P, O);
  }
  for (std::size_t k = chunk_geo_begin_[c], e = internal_offset_[c + 1]; k < e; ++k) {
    apply_block<true, false>(B[k], P, O);
  }
  const Index n = model_.mass_count();
  const SpringBlock* X = cross_blocks_.data();
  for (std::size_t k = cross_offset_[c] - n, e = cross_plain_end_[c]; k < e; ++k) {
    apply_block<false, true>(X[k], P, O);
  }
  for (std::size_t k = cross_geo_begin_[c], e = cross_offset_[c + 1] - n; k < e; ++k) {
    apply_block<true, true>(X[k], P, O);
  }
}

// The tool contact blocks of w = A p (calling thread, between the two halves of a product).
void World::add_tool_blocks(const double* P) {
  double* O = w_.data()->data();
  for (std::size_t k = 0; k < tool_block_count_; ++k) {
    const SpringBlock& s = tool_blocks_[k];
    const std::size_t ia = s.a3, ib = s.b3;
    const double q = s.alpha * (s.ux * (P[ia] - P[ib]) + s.uy * (P[ia + 1] - P[ib + 1]) + s.uz * (P[ia + 2] - P[ib + 2]));
    const double tx = q * s.ux, ty = q * s.uy, tz = q * s.uz;
    O[ia] += tx;
    O[ia + 1] += ty;
    O[ia + 2] += tz;
    O[ib] -= tx;
    O[ib + 1] -= ty;
    O[ib + 2] -= tz;
  }
}

namespace {
// z = M r for the symmetric 3x3 M stored as xx, xy, xz, yy, yz, zz.
inline void sym_apply(const std::array<double, 6>& M, const double* r, double* z) {
  z[0] = M[0] * r[0] + M[1] * r[1] + M[2] * r[2];
  z[1] = M[1] * r[0] + M[3] * r[1] + M[4] * r[2];
  z[2] = M[2] * r[0] + M[4] * r[1] + M[5] * r[2];
}
// The inverse of a symmetric positive definite 3x3 matrix (adjugate over determinant), times f.
inline std::array<double, 6> sym_inverse(const std::array<double, 6>& A, double f) {
  const double a = A[0], b = A[1], c = A[2], d = A[3], e = A[4], g = A[5];
  const double c00 = d * g - e * e, c01 = c * e - b * g, c02 = b * e - c * d;
  const double det = a * c00 + b * c01 + c * c02;
  const double s = f / det;
  return {s * c00, s * c01, s * c02, s * (a * g - c * c), s * (b * c - a * e), s * (a * d - b * b)};
}

// The CG's vector updates over [o0, o1) of the flat arrays, two doubles at a time (SSE2; o0 is
// even, as every chunk but the last has a multiple of 64 masses). Each sum is kept in two lanes,
// even and odd entries, added at the end: a fixed order, the same with or without SSE2.
//   p = z + b p; q = w + b q; returns p . q
inline double axpby_dot(const double* __restrict z, const double* __restrict w, double b,
                        double* __restrict p, double* __restrict q, std::size_t o0, std::size_t o1) {
  std::size_t o = o0;
  double s0 = 0.0, s1 = 0.0;
#if defined(__SSE2__)
  const __m128d bb = _mm_set1_pd(b);
  __m128d acc = _mm_setzero_pd();
  for (; o + 2 <= o1; o += 2) {
    const __m128d pv = _mm_add_pd(_mm_loadu_pd(z + o), _mm_mul_pd(bb, _mm_loadu_pd(p + o)));
    const __m128d qv = _mm_add_pd(_mm_loadu_pd(w + o), _mm_mul_pd(bb, _mm_loadu_pd(q + o)));
    _mm_storeu_pd(p + o, pv);
    _mm_storeu_pd(q + o, qv);
    acc = _mm_add_pd(acc, _mm_mul_pd(pv, qv));
  }
  s0 = _mm_cvtsd_f64(acc);
  s1 = _mm_cvtsd_f64(_mm_unpackhi_pd(acc, acc));
#else
  for (; o + 2 <= o1; o += 2) {
    p[o] = z[o] + b * p[o];
    p[o + 1] = z[o + 1] + b * p[o + 1];
    q[o] = w[o] + b * q[o];
    q[o + 1] = w[o + 1] + b * q[o + 1];
    s0 = s0 + p[o] * q[o];
    s1 = s1 + p[o + 1] * q[o + 1];
  }
#endif
  if (o < o1) {
    p[o] = z[o] + b * p[o];
    q[o] = w[o] + b * q[o];
    s0 = s0 + p[o] * q[o];
  }
  return s0 + s1;
}

//   x += a p; r -= a q; returns r . r
inline double update_xr(double a, const double* __restrict p, const double* __restrict q,
                        double* __restrict x, double* __restrict r, std::size_t o0, std::size_t o1) {
  std::size_t o = o0;
  double s0 = 0.0, s1 = 0.0;
#if defined(__SSE2__)
  const __m128d aa = _mm_set1_pd(a);
  __m128d acc = _mm_setzero_pd();
  for (; o + 2 <= o1; o += 2) {
    _mm_storeu_pd(x + o, _mm_add_pd(_mm_loadu_pd(x + o), _mm_mul_pd(aa, _mm_loadu_pd(p + o))));
    const __m128d rv = _mm_sub_pd(_mm_loadu_pd(r + o), _mm_mul_pd(aa, _mm_loadu_pd(q + o)));
    _mm_storeu_pd(r + o, rv);
    acc = _mm_add_pd(acc, _mm_mul_pd(rv, rv));
  }
  s0 = _mm_cvtsd_f64(acc);
  s1 = _mm_cvtsd_f64(_mm_unpackhi_pd(acc, acc));
#else
  for (; o + 2 <= o1; o += 2) {
    x[o] += a * p[o];
    x[o + 1] += a * p[o + 1];
    r[o] -= a * q[o];
    r[o + 1] -= a * q[o + 1];
    s0 = s0 + r[o] * r[o];
    s1 = s1 + r[o + 1] * r[o + 1];
  }
#endif
  if (o < o1) {
    x[o] += a * p[o];
    r[o] -= a * q[o];
    s0 = s0 + r[o] * r[o];
  }
  return s0 + s1;
}
}  // namespace

// Block-Jacobi preconditioned conjugate gradients, warm-started from the last step's dv and
// capped at solver.max_iterations, then a correction of each body's mean residual (the rigid
// translation mode, on which A acts as M) so that linear momentum is kept to rounding.
//
// Each product w = A v is two parallel phases: the owned springs of every chunk (matvec_springs),
// then the cross rows added to their masses, fused with the vector updates that need the whole of
// w. The search direction's product is formed as A p = A z + beta A p_old, so the next product
// only needs z (complete after the update phase) and p is updated in the same pass.
void World::solve() {
  const Index n = model_.mass_count();
  const bool driven = has_driven_;
  const Index* in_off = incoming_offset_.data();
  const Index* in_mass = incoming_mass_.data();
  const Index* in_row = incoming_row_.data();
  double* W = w_.data()->data();
  double* X = dv_.data()->data();
  double* R = r_.data()->data();
  double* Z = z_.data()->data();
  double* Pp = p_.data()->data();
  double* AP = ap_.data()->data();
  const double* Bv = rhs_.data()->data();
  const double h = model_.dt_s;
  // The cross rows into chunk c, and the driven rows zeroed.
  auto finish_rows = [=, this](Index c) {
    for (Index k = in_off[c]; k < in_off[c + 1]; ++k) {
      const std::size_t i = 3 * static_cast<std::size_t>(in_mass[k]);
      const std::size_t o = 3 * static_cast<std::size_t>(in_row[k]);
      W[i] += W[o];
      W[i + 1] += W[o + 1];
      W[i + 2] += W[o + 2];
    }
    if (driven) {
      const Index m0 = c * chunk_masses_, m1 = std::min(n, m0 + chunk_masses_);
      for (Index i = m0; i < m1; ++i) {
        const double f = free_dof_[i];
        W[3 * i] *= f;
        W[3 * i + 1] *= f;
        W[3 * i + 2] *= f;
      }
    }
  };

  // Start: b, the preconditioner, r = b - A x0, z = M^-1 r.
  for_chunks(mass_chunks_, [&, this](Index c) {
    const Index m0 = c * chunk_masses_, m1 = std::min(n, m0 + chunk_masses_);
    for (Index i = m0; i < m1; ++i) {
      rhs_[i] = free_dof_[i] * (rhs_[i] + h * force_[i]);
      precond_[i] = free_dof_[i] == 0.0 ? std::array<double, 6>{} : sym_inverse(precond_[i], 1.0);
    }
    matvec_springs(c, X, true);
  });
  add_tool_blocks(X);
  for_chunks(mass_chunks_, [&, this](Index c) {
    finish_rows(c);
    const Index m0 = c * chunk_masses_, m1 = std::min(n, m0 + chunk_masses_);
    double rz = 0, rr = 0, bb = 0;
    for (Index i = m0; i < m1; ++i) {
      const std::size_t o = 3 * static_cast<std::size_t>(i);
      R[o] = Bv[o] - W[o];
      R[o + 1] = Bv[o + 1] - W[o + 1];
      R[o + 2] = Bv[o + 2] - W[o + 2];
      sym_apply(precond_[i], R + o, Z + o);
      rz += R[o] * Z[o] + R[o + 1] * Z[o + 1] + R[o + 2] * Z[o + 2];
      rr += R[o] * R[o] + R[o + 1] * R[o + 1] + R[o + 2] * R[o + 2];
      bb += Bv[o] * Bv[o] + Bv[o + 1] * Bv[o + 1] + Bv[o + 2] * Bv[o + 2];
    }
    partial_[c] = Partial{rz, rr, bb, 0, 0};
  });
  double rz = 0, rr = 0, bnorm2 = 0;
  for (Index c = 0; c < mass_chunks_; ++c) {
    rz += partial_[c].s0;
    rr += partial_[c].s1;
    bnorm2 += partial_[c].s2;
  }
  // An absolute floor: a residual momentum of 1e-15 kg m/s per mass is far below anything the
  // step resolves, and stops CG from chasing rounding when the right-hand side is near zero.
  const double abs_floor2 = 1e-30 * static_cast<double>(n);
  const double tol2 = std::max(model_.solver.tolerance * model_.solver.tolerance * bnorm2, abs_floor2);

  int it = 0;
  bool first = true;
  while (it < model_.solver.max_iterations && rr > tol2) {
    // w = A z; p = z + beta p; A p = w + beta A p; p.Ap.
    for_chunks(mass_chunks_, [&, this](Index c) { matvec_springs(c, Z, false); });
    add_tool_blocks(Z);
    const double beta = cg_beta_;
    for_chunks(mass_chunks_, [&, this](Index c) {
      finish_rows(c);
      const std::size_t o0 = 3 * static_cast<std::size_t>(c) * chunk_masses_;
      const std::size_t o1 = 3 * static_cast<std::size_t>(std::min(n, (c + 1) * chunk_masses_));
      const double b = first ? 0.0 : beta;  // first: p = z (p holds no direction yet)
      if (first) {
        std::fill(Pp + o0, Pp + o1, 0.0);
        std::fill(AP + o0, AP + o1, 0.0);
      }
      const double pap = axpby_dot(Z, W, b, Pp, AP, o0, o1);
      partial_[c].s0 = pap;
    });
    first = false;
    double pap = 0;
    for (Index c = 0; c < mass_chunks_; ++c) pap += partial_[c].s0;
    if (!(pap > 0.0)) break;
    const double alpha = rz / pap;
    // x += alpha p; r -= alpha A p; z = M^-1 r.
    for_chunks(mass_chunks_, [&, this](Index c) {
      const Index m0 = c * chunk_masses_, m1 = std::min(n, m0 + chunk_masses_);
      const double rrc = update_xr(alpha, Pp, AP, X, R, 3 * static_cast<std::size_t>(m0),
                                   3 * static_cast<std::size_t>(m1));
      double rzc = 0;
      for (Index i = m0; i < m1; ++i) {
        const std::size_t o = 3 * static_cast<std::size_t>(i);
        sym_apply(precond_[i], R + o, Z + o);
        rzc += R[o] * Z[o] + R[o + 1] * Z[o + 1] + R[o + 2] * Z[o + 2];
      }
      partial_[c].s0 = rzc;
      partial_[c].s1 = rrc;
    });
    double rz_new = 0;
    rr = 0;
    for (Index c = 0; c < mass_chunks_; ++c) {
      rz_new += partial_[c].s0;
      rr += partial_[c].s1;
    }
    cg_beta_ = rz_new / rz;
    rz = rz_new;
    ++it;
  }
  profile_.cg_iterations = it;
  profile_.cg_relative_residual = bnorm2 > 0.0 ? std::sqrt(rr / bnorm2) : 0.0;

  // Each free body's mean residual, per (chunk, body) segment, summed in segment order. With a
  // drive or a tool coupling A no longer acts as M on a translation; the drive or the coupling
  // sets the momentum anyway. The correction itself is applied in integrate().
  for_chunks(mass_chunks_, [this](Index c) {
    for (Index g = segment_offset_[c]; g < segment_offset_[c + 1]; ++g) {
      const Segment& seg = segments_[g];
      Vec3 rsum = Vec3::Zero();
      double msum = 0.0;
      if (!body_held_[seg.body]) {
        for (Index i = seg.begin; i < seg.end; ++i) {
          rsum += r_[i];
          msum += model_.mass_kg[i];
        }
      }
      segment_rsum_[g] = rsum;
      segment_msum_[g] = msum;
    }
  });
  std::fill(body_correction_.begin(), body_correction_.end(), Vec3::Zero());
  std::fill(body_corrected_.begin(), body_corrected_.end(), 0);
  std::size_t g = 0;
  for (std::size_t bi = 0; bi < model_.bodies.size(); ++bi) {
    Vec3 rsum = Vec3::Zero();
    double msum = 0.0;
    for (; g < segments_.size() && segments_[g].body == bi; ++g) {
      rsum += segment_rsum_[g];
      msum += segment_msum_[g];
    }
    if (body_held_[bi] || msum <= 0.0) continue;
    body_correction_[bi] = rsum / msum;
    body_corrected_[bi] = 1;
  }
}

// The momentum correction, v += dv, x += h v (the new velocity moves the masses), and the floor:
// a perfectly elastic plane; a mass below it is put back on it and its normal velocity, if it
// points into the floor, is reversed.
void World::integrate() {
  const double h = model_.dt_s;
  const Index n = model_.mass_count();
  const bool floor = model_.floor.enabled;
  const double zf = model_.floor.height_m;
  for_chunks(mass_chunks_, [&, this](Index c) {
    const Index m0 = c * chunk_masses_, m1 = std::min(n, m0 + chunk_masses_);
    Index hits = 0;
    for (Index i = m0; i < m1; ++i) {
      const Index b = model_.body_of_mass[i];
      if (body_corrected_[b]) dv_[i] += body_correction_[b];
      Vec3& v = state_.velocity_m_per_s[i];
      Vec3& x = state_.position_m[i];
      v += dv_[i];
      x += h * v;
      state_.solver_warm_start[i] = dv_[i];
      if (!floor || x.z() >= zf || free_dof_[i] == 0.0) continue;
      x.z() = zf;
      if (v.z() < 0.0) v.z() = -v.z();
      ++hits;
    }
    partial_[c].count0 = hits;
  });
  Index hits = 0;
  for (Index c = 0; c < mass_chunks_; ++c) hits += partial_[c].count0;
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
    if (i % chunk_masses_ == 0) cand_chunk_offset_[i / chunk_masses_] = nc;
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
  cand_chunk_offset_[mass_chunks_] = nc;
  profile_.contact_candidates = nc;

  // Counting sort of the candidates into hash buckets (in ascending candidate order).
  const std::uint32_t nb = bucket_mask_ + 1;
  std::fill(bucket_start_.begin(), bucket_start_.end(), 0);
  for (Index c = 0; c < nc; ++c) ++bucket_start_[cand_bucket_[c] + 1];
  for (std::uint32_t k = 0; k < nb; ++k) bucket_start_[k + 1] += bucket_start_[k];
  std::copy(bucket_start_.begin(), bucket_start_.end() - 1, bucket_fill_.begin());
  for (Index c = 0; c < nc; ++c) bucket_entries_[bucket_fill_[cand_bucket_[c]]++] = c;

  // Narrow phase, per mass chunk (its candidates), in parallel: each chunk writes its pairs to its
  // own range of pairs_ (and tool_pairs_), then the ranges are joined in chunk order. A pair is
  // taken from its lower candidate; two of the 8 cells may share a bucket, so a pair can be found
  // twice: duplicates are dropped after the sort (which orders the pairs completely, so the
  // result does not depend on the order they were found in).
  const std::size_t region = pairs_.size() / std::max<Index>(1, mass_chunks_);
  const std::size_t tool_region = tool_pairs_.size() / std::max<Index>(1, mass_chunks_);
  for_chunks(mass_chunks_, [&, this](Index ch) {
    ContactPair* out = pairs_.data() + ch * region;
    ContactPair* tool_out = tool_region ? tool_pairs_.data() + ch * tool_region : nullptr;
    std::size_t np_c = 0, nt_c = 0;
    Index overflow_c = 0;
    for (Index c = cand_chunk_offset_[ch]; c < cand_chunk_offset_[ch + 1]; ++c) {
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
            if (nt_c < tool_region) {
              tool_out[nt_c++] = {d2, std::min(i, j), std::max(i, j)};
            } else {
              ++overflow_c;
            }
            continue;
          }
          if (d2 > dc2) continue;
          if (np_c < region) {
            out[np_c++] = {d2, i, j};
          } else {
            ++overflow_c;
          }
        }
      }
    }
    partial_[ch].count0 = static_cast<Index>(np_c);
    partial_[ch].count1 = static_cast<Index>(nt_c);
    partial_[ch].s0 = static_cast<double>(overflow_c);
  });
  std::size_t np = 0;
  Index overflow = 0;
  tool_pair_count_ = 0;
  for (Index ch = 0; ch < mass_chunks_; ++ch) {
    const Partial& pc = partial_[ch];
    if (np != ch * region) {
      std::copy_n(pairs_.begin() + static_cast<std::ptrdiff_t>(ch * region), pc.count0,
                  pairs_.begin() + static_cast<std::ptrdiff_t>(np));
    }
    np += pc.count0;
    if (tool_region != 0 && tool_pair_count_ != ch * tool_region) {
      std::copy_n(tool_pairs_.begin() + static_cast<std::ptrdiff_t>(ch * tool_region), pc.count1,
                  tool_pairs_.begin() + static_cast<std::ptrdiff_t>(tool_pair_count_));
    }
    tool_pair_count_ += pc.count1;
    overflow += static_cast<Index>(pc.s0);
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

// The return mapping of every connected spring at its new length, over the springs each mass chunk
// owns (the same springs, so the same thread, as in assemble_springs: the spring state stays in
// that thread's cache). Only what changes is written. Each chunk keeps its breaks in its own range
// of broken_scratch_; they are gathered in chunk order and sorted, so the events are in ascending
// spring order.
void World::update_springs_chunk(Index c) {
  const auto& x = state_.position_m;
  Index yielded = 0, broken = 0;
  for (Index k = owned_offset_[c]; k < owned_offset_[c + 1]; ++k) {
    const Index s = owned_spring_[k];
    if (!state_.spring_connected[s]) continue;
    const Index a = model_.spring_a[s], b = model_.spring_b[s];
    const double l = (x[b] - x[a]).norm();
    SpringState ss{state_.spring_yield_ratio[s], state_.spring_plastic_m[s], true};
    const SpringEvent ev = update_spring_state(model_.spring_params[s], ss, l);
    if (ev == SpringEvent::kYielded) {
      state_.spring_yield_ratio[s] = ss.yield_ratio;
      state_.spring_plastic_m[s] = ss.plastic_m;
      state_.spring_loading[s] = 1;
      ++yielded;
      continue;
    }
    if (state_.spring_loading[s]) state_.spring_loading[s] = 0;
    if (ev == SpringEvent::kBroke) {
      state_.spring_connected[s] = 0;
      broken_scratch_[owned_offset_[c] + broken++] = s;
    }
  }
  partial_[c].count0 = yielded;
  partial_[c].count1 = broken;
}

void World::update_springs() {
  for_chunks(mass_chunks_, [this](Index c) { update_springs_chunk(c); });
  Index yielded = 0;
  for (Index c = 0; c < mass_chunks_; ++c) {
    yielded += partial_[c].count0;
    for (Index k = 0; k < partial_[c].count1; ++k) {
      const Index s = broken_scratch_[owned_offset_[c] + k];
      --mass_spring_count_[model_.spring_a[s]];
      --mass_spring_count_[model_.spring_b[s]];
      broken_events_[broken_event_count_++] = s;
    }
  }
  std::sort(broken_events_.begin(), broken_events_.begin() + static_cast<std::ptrdiff_t>(broken_event_count_));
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
