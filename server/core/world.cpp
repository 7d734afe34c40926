// World: construction, the step as an orchestrator of timed phases (each phase in its own file,
// core/phases.hpp), restoring a state, and the queries.
#include "core/world.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/phases.hpp"
#include "core/spring_kernel.hpp"
#include "core/worker_pool.hpp"

namespace kudaku::core {

namespace {

using Clock = std::chrono::steady_clock;

double micros_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
}

// Adds the time fn takes to `us`.
template <class F>
void timed(double& us, F&& fn) {
  const auto t0 = Clock::now();
  fn();
  us += micros_since(t0);
}

}  // namespace

std::string_view first_difference(const State& a, const State& b) {
  std::string_view out;
  for_each_state_field(a, b, [&out](const StateField& f, const auto& x, const auto& y) {
    if (!out.empty()) return;
    const auto bx = state_field_bytes(x), by = state_field_bytes(y);
    if (bx.size() != by.size() || (!bx.empty() && std::memcmp(bx.data(), by.data(), bx.size()) != 0)) {
      out = f.name;
    }
  });
  return out;
}

World::World(const SceneDesc& scene, const WorldOptions& options)
    : options_(options), scratch_(std::make_unique<Scratch>()) {
  compile_model(scene, model_, state_);
  const Index n = model_.mass_count();
  // At least kMinChunkMasses masses a chunk, at most kMaxChunks chunks (in multiples of 64 masses);
  // the size depends on the mass count only, never on the thread count.
  const Index per_max = ((n + kMaxChunks - 1) / kMaxChunks + 63) / 64 * 64;
  chunk_masses_ = std::max(kMinChunkMasses, per_max);
  step_threads_ = n >= options_.parallel_min_masses ? std::max(1, options_.threads) : 1;
  allocate_scratch(model_, step_threads_, chunk_masses_, *scratch_);
  scratch_->tool_broad_phase = options_.tool_broad_phase;
  scratch_->use_avx2 = cpu_has_avx2();
  pool_ = std::make_unique<WorkerPool>(step_threads_, options_.on_worker_start, options_.worker_spin_us);
  refresh_drives();
  update_fragments(model_, state_, *scratch_);
  build_surface(model_, state_, *scratch_);
}

World::~World() = default;
World::World(World&&) noexcept = default;
World& World::operator=(World&&) noexcept = default;

int World::threads() const { return std::max(1, options_.threads); }

// Which masses a drive holds at the current tick (a drive lets go at its release tick).
void World::refresh_drives() {
  Scratch& w = *scratch_;
  const Index n = model_.mass_count();
  for (Index i = 0; i < n; ++i) {
    const Index b = model_.body_of_mass[i];
    const bool held = model_.driven[i] && state_.tick < model_.drive_release_tick[b];
    w.free_dof[i] = held ? 0.0 : 1.0;
    w.inv_mass_eff[i] = held ? 0.0 : model_.inv_mass[i];
  }
  w.any_com_driven = false;
  for (std::size_t b = 0; b < model_.bodies.size(); ++b) {
    w.body_com_driven[b] = model_.drive_center_of_mass[b] && state_.tick < model_.drive_release_tick[b];
    w.any_com_driven = w.any_com_driven || w.body_com_driven[b];
  }
  w.any_held = !model_.tools.empty();
  for (std::size_t b = 0; b < model_.bodies.size(); ++b) {
    const BodyInfo& body = model_.bodies[b];
    bool held = model_.tool_of_body[b] >= 0;
    for (Index i = body.first_mass; i < body.first_mass + body.mass_count && !held; ++i) {
      held = w.free_dof[i] == 0.0;
    }
    w.body_held[b] = held ? 1 : 0;
    w.any_held = w.any_held || held;
  }
}

void World::set_state(const State& s) {
  const std::size_t n = model_.mass_count(), ns = model_.spring_count(), nt = model_.tools.size(),
                    na = model_.friction_anchor_count();
  for_each_state_field(s, [&](const StateField& f, const auto& v) {
    if constexpr (requires { v.size(); }) {
      const std::size_t want = f.extent == StateExtent::kMasses    ? n
                               : f.extent == StateExtent::kSprings ? ns
                               : f.extent == StateExtent::kAnchors ? na
                                                                   : nt;
      if (v.size() != want) {
        throw std::invalid_argument("state field " + std::string(f.name) + " has " +
                                    std::to_string(v.size()) + " entries, the model needs " +
                                    std::to_string(want));
      }
    }
  });
  // A friction anchor is released or on a face of the model, with finite weights and a static
  // share in [0, 1] (a hostile snapshot must not index past the faces).
  for (std::size_t a = 0; a < na; ++a) {
    const std::string at = " of anchor " + std::to_string(a);
    if (s.friction_face[a] != kNoAnchor && s.friction_face[a] >= model_.face_count())
      throw std::invalid_argument("state field friction_face" + at + " is " + std::to_string(s.friction_face[a]) +
                                  ", the model has " + std::to_string(model_.face_count()) + " faces");
    if (!s.friction_body_point[a].allFinite() || !s.friction_tool_point[a].allFinite())
      throw std::invalid_argument("state field friction_body_point or friction_tool_point" + at + " is not finite");
    if (!(s.friction_static_share[a] >= 0.0 && s.friction_static_share[a] <= 1.0))
      throw std::invalid_argument("state field friction_static_share" + at + " is " +
                                  std::to_string(s.friction_static_share[a]) + ", allowed [0, 1]");
  }
  state_ = s;
  Scratch& w = *scratch_;
  // What is derived from the state: the drives' hold, the springs per mass, the fragments; the
  // contact list is built anew.
  refresh_drives();
  for (Index i = 0; i < model_.mass_count(); ++i) {
    std::uint8_t c = 0;
    for (Index e = model_.adj_offset[i]; e < model_.adj_offset[i + 1]; ++e) {
      c += state_.spring_connected[model_.adj_spring[e]];
    }
    w.mass_spring_count[i] = c;
  }
  w.list_dirty = true;
  w.building = false;  // a spread build's snapshot is of the state before
  w.broken_event_count = 0;
  std::fill(w.body_recount.begin(), w.body_recount.end(), 0);
  update_fragments(model_, state_, w);
  build_surface(model_, state_, w);
}

void World::set_tool_target(Index tool, const Vec3& position_m, const Quat& orientation) {
  state_.tool_target_position_m[tool] = position_m;
  state_.tool_target_orientation[tool] = orientation;
}

const ToolWrench& World::tool_wrench(Index tool) const { return scratch_->wrench[tool]; }

void World::step() {
  const auto t_start = Clock::now();
  profile_ = StepProfile{};
  Scratch& w = *scratch_;
  w.broken_event_count = 0;
  if (model_.mass_count() == 0) {  // an empty scene: only time passes
    ++state_.tick;
    return;
  }
  const Parallel par(pool_.get(), step_threads_);
  StepContext c{model_, state_, w, par, profile_};
  tool_begin_step(c);
  if (model_.integrator == Integrator::kSymplectic) {
    const int N = model_.substeps;
    const double h = model_.dt_s / static_cast<double>(N);
    profile_.substeps = N;
    for (int k = 0; k < N; ++k) {
      timed(profile_.contact_us, [&] { contact_list_refresh(c, ListWork::kCheck); });
      timed(profile_.forces_us, [&] {
        center_of_mass_drives(c, false);
        tool_forces_substep(c, k);
        spring_forces(c);
      });
      timed(profile_.integrate_us, [&] { integrate_symplectic(c, h); });
      timed(profile_.contact_us, [&] {
        contact_list_refresh(c, k + 1 == N ? ListWork::kAdvanceOrStart : ListWork::kAdvance);
        contact_narrow(c);
        contact_resolve(c);
      });
    }
  } else {
    profile_.substeps = 1;
    timed(profile_.forces_us, [&] {
      center_of_mass_drives(c, true);
      contact_list_refresh(c, ListWork::kCheck);
      assemble_implicit(c);
    });
    timed(profile_.solve_us, [&] { solve_implicit(c); });
    timed(profile_.integrate_us, [&] { integrate_implicit(c); });
    timed(profile_.contact_us, [&] {
      contact_list_refresh(c, ListWork::kAdvanceOrStart);
      contact_narrow(c);
      contact_resolve(c);
    });
    timed(profile_.plasticity_us, [&] { plasticity(c, true); });
  }
  if (w.broken_event_count > 0) {
    timed(profile_.fragments_us, [&] {
      std::sort(w.broken_events.begin(), w.broken_events.begin() + static_cast<std::ptrdiff_t>(w.broken_event_count));
      update_fragments_after_breaks(model_, state_, w);
    });
  }
  profile_.springs_broken = static_cast<Index>(w.broken_event_count);
  const ContactList& live = w.live();
  profile_.contact_list_pairs = static_cast<Index>(live.list_count + live.tool_list_count);
  profile_.contact_candidates = live.cand_count + live.late_count;
  tool_end_step(c);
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

std::span<const Index> World::broken_last_step() const {
  return {scratch_->broken_events.data(), scratch_->broken_event_count};
}

std::span<const Index> World::fragment_of_mass() const {
  recount_fragments(model_, state_, *scratch_);
  return scratch_->fragment_root;
}

std::span<const SurfaceTriangle> World::surface() const {
  return {scratch_->surface_tri.data(), scratch_->surface_count};
}

std::uint8_t World::spring_count_at(Index i) const { return scratch_->mass_spring_count[i]; }

bool World::held_by_drive(Index i) const { return scratch_->free_dof[i] == 0.0; }

BodyStats World::body_stats(Index b) const {
  recount_fragments(model_, state_, *scratch_);
  const Scratch& w = *scratch_;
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
  Index largest_root = body.first_mass, largest = 0;
  for (Index i = body.first_mass; i < body.first_mass + body.mass_count; ++i) {
    const Vec3& x = state_.position_m[i];
    st.center_of_mass_m += model_.mass_kg[i] * x;
    st.velocity_m_per_s += model_.mass_kg[i] * state_.velocity_m_per_s[i];
    st.bounds_min_m = st.bounds_min_m.cwiseMin(x);
    st.bounds_max_m = st.bounds_max_m.cwiseMax(x);
    m += model_.mass_kg[i];
    if (w.fragment_root[i] == i && w.fragment_size[i] > largest) {
      largest = w.fragment_size[i];
      largest_root = i;
    }
  }
  if (m > 0.0) {
    st.center_of_mass_m /= m;
    st.velocity_m_per_s /= m;
  }
  st.fragments = w.body_fragments[b];
  st.debris = w.body_debris[b];
  st.largest_fragment = w.body_largest_fragment[b];
  st.broken_fraction = st.springs ? static_cast<double>(st.broken) / st.springs : 0.0;
  st.yielded_fraction = st.springs ? static_cast<double>(st.yielded) / st.springs : 0.0;
  st.largest_fragment_share = st.masses ? static_cast<double>(st.largest_fragment) / st.masses : 0.0;

  // Shape change of the largest fragment: the best rigid motion from its initial positions to the
  // current ones (Kabsch), and the RMS distance left; over the body's initial radius of gyration.
  if (body.mass_count > 0) {
    Vec3 c0 = Vec3::Zero(), c1 = Vec3::Zero(), g0 = Vec3::Zero();
    Index k = 0;
    for (Index i = body.first_mass; i < body.first_mass + body.mass_count; ++i) {
      g0 += model_.initial_position_m[i];
      if (w.fragment_root[i] != largest_root) continue;
      c0 += model_.initial_position_m[i];
      c1 += state_.position_m[i];
      ++k;
    }
    g0 /= static_cast<double>(body.mass_count);
    double gyr = 0.0;
    for (Index i = body.first_mass; i < body.first_mass + body.mass_count; ++i) {
      gyr += (model_.initial_position_m[i] - g0).squaredNorm();
    }
    st.size_m = std::sqrt(gyr / static_cast<double>(body.mass_count));
    c0 /= static_cast<double>(k);
    c1 /= static_cast<double>(k);
    Mat3 h = Mat3::Zero();
    for (Index i = body.first_mass; i < body.first_mass + body.mass_count; ++i) {
      if (w.fragment_root[i] != largest_root) continue;
      h += (model_.initial_position_m[i] - c0) * (state_.position_m[i] - c1).transpose();
    }
    const Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Mat3 d = Mat3::Identity();
    d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
    const Mat3 rot = svd.matrixV() * d * svd.matrixU().transpose();
    double s2 = 0.0;
    for (Index i = body.first_mass; i < body.first_mass + body.mass_count; ++i) {
      if (w.fragment_root[i] != largest_root) continue;
      s2 += (rot * (model_.initial_position_m[i] - c0) - (state_.position_m[i] - c1)).squaredNorm();
    }
    st.shape_change_m = std::sqrt(s2 / static_cast<double>(k));
    st.shape_change = st.size_m > 0.0 ? st.shape_change_m / st.size_m : 0.0;
  }
  st.outcome = classify_outcome(model_.classifier, OutcomeMeasures{st.yielded_fraction, st.broken_fraction,
                                                                   st.largest_fragment_share, st.shape_change});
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
