// Model compile: the lattice of every body, drives, tools, the adjacency, the stability bound and
// the substeps; the initial State; the scratch buffers (docs/model.md, "Bodies", "Stability
// bound").
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/lattice.hpp"
#include "core/model.hpp"
#include "core/phases.hpp"
#include "core/scene.hpp"
#include "core/state.hpp"

namespace kudaku::core {

std::string_view integrator_name(Integrator i) {
  switch (i) {
    case Integrator::kSymplectic: return "symplectic";
    case Integrator::kImplicit: return "implicit";
  }
  return "unknown";
}

namespace {

std::uint32_t next_pow2(std::uint32_t v) {
  std::uint32_t p = 1;
  while (p < v) p <<= 1;
  return p;
}

// Tool contact springs assumed to act on one mass at once, along one direction, in the bound: a
// surface mass pressed by a tool touches the tool's masses nearest to it (one to three in the
// shipped tools' lattices); docs/model.md, "Stability bound".
constexpr double kToolContactsPerMass = 3.0;

}  // namespace

void compile_model(const SceneDesc& scene, Model& model, State& state) {
  if (!(scene.dt_s > 0.0)) throw std::invalid_argument("dt must be positive");
  model = Model{};
  state = State{};
  model.dt_s = scene.dt_s;
  model.gravity_m_per_s2 = scene.gravity_m_per_s2;
  model.floor = scene.floor;
  model.contact_enabled = scene.contact.enabled;
  model.tool_contact_k = scene.contact.tool_stiffness_n_per_m;
  model.tool_contact_c = scene.contact.tool_damping_ns_per_m;
  model.max_pairs_per_mass = std::max(1, scene.contact.max_pairs_per_mass);
  model.contact_build_substeps = std::max(1, scene.contact.build_substeps);
  model.solver = scene.solver;
  model.classifier = scene.classifier;
  model.integrator = scene.solver.integrator;

  double min_spacing = std::numeric_limits<double>::infinity();
  for (const BodyDesc& bd : scene.bodies) {
    const LatticeBody lat = build_lattice(bd.shape, bd.spacing_m);
    BodyInfo info;
    info.first_mass = model.mass_count();
    info.mass_count = static_cast<Index>(lat.positions_m.size());
    info.first_spring = model.spring_count();
    info.spring_count = static_cast<Index>(lat.springs.size());
    info.material = bd.material;
    const Index body_index = static_cast<Index>(model.bodies.size());
    model.bodies.push_back(info);
    model.body_names.push_back(bd.name);
    min_spacing = std::min(min_spacing, bd.spacing_m);

    const Mat3 R = bd.orientation.normalized().toRotationMatrix();
    // The drive's handle: the masses farthest back along the drive velocity (ties by index).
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
    model.drive_release_tick.push_back(
        std::isfinite(bd.drive_duration_s)
            ? static_cast<std::uint64_t>(std::llround(std::max(0.0, bd.drive_duration_s) / scene.dt_s))
            : std::numeric_limits<std::uint64_t>::max());
    if (bd.drive_center_of_mass && bd.drive_handle_fraction > 0.0) {
      throw std::invalid_argument("body " + bd.name + ": a drive holds either a handle or the centre of mass");
    }
    model.drive_center_of_mass.push_back(bd.drive_center_of_mass ? 1 : 0);
    model.drive_velocity_m_per_s.push_back(bd.drive_velocity_m_per_s);
    model.tool_of_body.push_back(-1);
    if (bd.tool.enabled && !lat.positions_m.empty()) {
      // The coupling's handle: the masses highest along +z of the body frame (ties by index).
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
      // The surface contact's capsule: a tool carved from one capsule or sphere, carried by the
      // rigid motion fitted to its handle masses (or to all its masses when those of the handle lie
      // on a line); the fit needs masses not all on a line.
      const bool capsule = bd.shape.kind == Shape::Kind::kCapsule || bd.shape.kind == Shape::Kind::kSphere;
      if (scene.contact.tool_surface && scene.solver.integrator == Integrator::kSymplectic && capsule &&
          lat.positions_m.size() >= 3) {
        // Masses (lattice indices) whose rest positions span a plane at least: their centroid and
        // offsets, or false.
        const auto spans = [&](const std::vector<Index>& which, Vec3& c0, std::vector<Vec3>& off) {
          c0 = Vec3::Zero();
          for (const Index i : which) c0 += bd.position_m + R * lat.positions_m[i];
          c0 /= static_cast<double>(which.size());
          Mat3 C = Mat3::Zero();
          off.clear();
          for (const Index i : which) {
            off.push_back(bd.position_m + R * lat.positions_m[i] - c0);
            C += off.back() * off.back().transpose();
          }
          const Eigen::SelfAdjointEigenSolver<Mat3> eig(C, Eigen::EigenvaluesOnly);
          return which.size() >= 3 && eig.eigenvalues()(1) > 1e-6 * eig.eigenvalues()(2);
        };
        std::vector<Index> which(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(count));
        Vec3 c0;
        std::vector<Vec3> off;
        bool ok = spans(which, c0, off);
        if (!ok) {
          which.resize(lat.positions_m.size());
          for (Index i = 0; i < which.size(); ++i) which[i] = i;
          ok = spans(which, c0, off);
        }
        if (ok) {
          tool.surface = true;
          tool.first_mass = info.first_mass;
          tool.mass_count = info.mass_count;
          tool.rest_centroid = c0;
          const double half = bd.shape.kind == Shape::Kind::kCapsule ? 0.5 * bd.shape.length_m : 0.0;
          const Vec3 axis = bd.shape.rotation.normalized() * Vec3(0, 0, half);
          tool.rest_p0 = bd.position_m + R * (bd.shape.offset_m - axis);
          tool.rest_p1 = bd.position_m + R * (bd.shape.offset_m + axis);
          tool.radius_m = bd.shape.radius_m;
          for (const Index i : which) tool.fit_mass.push_back(info.first_mass + i);
          tool.fit_offset = off;
        }
      }
      tool.k_per_mass = bd.tool.stiffness_n_per_m / static_cast<double>(count);
      tool.c_per_mass = bd.tool.damping_ns_per_m / static_cast<double>(count);
      tool.max_force_n = bd.tool.max_force_n;
      model.tool_of_body.back() = static_cast<std::int32_t>(model.tools.size());
      model.tools.push_back(std::move(tool));
      state.tool_target_position_m.push_back(bd.position_m);
      state.tool_previous_position_m.push_back(bd.position_m);
      state.tool_target_orientation.push_back(bd.orientation.normalized());
      state.tool_previous_orientation.push_back(bd.orientation.normalized());
    }
    for (std::size_t m = 0; m < lat.positions_m.size(); ++m) {
      const Vec3 rel = R * lat.positions_m[m];
      model.mass_kg.push_back(bd.material.mass_kg);
      model.inv_mass.push_back(1.0 / bd.material.mass_kg);
      model.driven.push_back(driven[m]);
      model.body_of_mass.push_back(body_index);
      model.initial_position_m.push_back(bd.position_m + rel);
      state.position_m.push_back(bd.position_m + rel);
      state.velocity_m_per_s.push_back(driven[m] ? bd.drive_velocity_m_per_s
                                                 : Vec3(bd.velocity_m_per_s +
                                                        bd.angular_velocity_rad_per_s.cross(rel)));
    }
    const SpringParams params{bd.spacing_m, bd.material.k1_n_per_m, bd.material.k2_n_per_m,
                              bd.material.break_ratio};
    for (const LatticeSpring& s : lat.springs) {
      model.spring_a.push_back(info.first_mass + s.a);
      model.spring_b.push_back(info.first_mass + s.b);
      model.spring_params.push_back(params);
      model.spring_gamma.push_back(bd.material.gamma_ns_per_m);
      model.spring_initial_yield_ratio.push_back(bd.material.yield_ratio);
      state.spring_yield_ratio.push_back(bd.material.yield_ratio);
      state.spring_plastic_m.push_back(0.0);
      state.spring_connected.push_back(1);
      state.spring_loading.push_back(0);
    }
    add_body_cells(model, lat, info.first_mass, info.first_spring);
    model.body_spacing_m.push_back(bd.spacing_m);
    model.body_face_area_m2.push_back(std::sqrt(3.0) / 4.0 * bd.spacing_m * bd.spacing_m);
  }
  finish_surface_topology(model);
  const Index n = model.mass_count();
  const Index ns = model.spring_count();
  const bool spaced = std::isfinite(min_spacing);
  model.contact_distance_m = spaced ? scene.contact.distance_ratio * min_spacing : 0.0;
  model.tool_contact_distance_m = spaced ? scene.contact.tool_distance_ratio * min_spacing : 0.0;
  model.contact_skin_m = spaced ? scene.contact.skin_ratio * min_spacing : 0.0;
  model.tool_contact_thickness_m = spaced ? scene.contact.tool_thickness_ratio * min_spacing : 0.0;
  state.solver_warm_start.assign(n, Vec3::Zero());

  // Friction (docs/model.md, "Friction"): per tool carved from a capsule or sphere and body not a
  // tool, the larger static and the larger dynamic coefficient of the two materials. No anchors
  // at all when every pair is frictionless, so such a scene's state is what it was without them.
  {
    const std::size_t nb = model.bodies.size();
    std::vector<double> mu_s(model.tools.size() * nb, 0.0), mu_d(model.tools.size() * nb, 0.0);
    bool any = false;
    for (std::size_t t = 0; t < model.tools.size(); ++t) {
      const Model::Tool& tool = model.tools[t];
      if (!tool.surface) continue;
      const Material& tm = model.bodies[tool.body].material;
      for (std::size_t b = 0; b < nb; ++b) {
        if (model.tool_of_body[b] >= 0) continue;
        const Material& bm = model.bodies[b].material;
        mu_s[t * nb + b] = std::max(tm.friction_static, bm.friction_static);
        mu_d[t * nb + b] = std::max(tm.friction_dynamic, bm.friction_dynamic);
        any = any || mu_s[t * nb + b] > 0.0 || mu_d[t * nb + b] > 0.0;
      }
    }
    if (any) {
      model.friction_static = std::move(mu_s);
      model.friction_dynamic = std::move(mu_d);
      for (std::size_t b = 0; b < nb; ++b) model.friction_slip_m.push_back(Model::kFrictionSlipRatio * model.body_spacing_m[b]);
      model.friction_k = model.tool_contact_k;
      // Damped over a tick (c_t = k_t dt): with the contact's own damping (0.05 N s/m) the tool,
      // held by a stiff coupling (the Falcon's 2000 N/m), swung sideways across the slide, the
      // friction's direction swinging by up to 25 degrees and the force against the motion 7 %
      // short of mu_d N.
      model.friction_c = model.tool_contact_k * model.dt_s;
      model.friction_heal_s = Model::kFrictionHealS;
      const std::size_t na = model.friction_static.size();
      state.friction_face.assign(na, kNoAnchor);
      state.friction_body_point.assign(na, Vec3::Zero());
      state.friction_tool_point.assign(na, Vec3::Zero());
      state.friction_static_share.assign(na, 1.0);
    }
  }

  model.body_springs_uniform.assign(model.bodies.size(), 1);
  for (std::size_t b = 0; b < model.bodies.size(); ++b) {
    const BodyInfo& body = model.bodies[b];
    for (Index s = body.first_spring; s < body.first_spring + body.spring_count; ++s) {
      const SpringParams& p = model.spring_params[s];
      const SpringParams& q = model.spring_params[body.first_spring];
      if (std::memcmp(&p, &q, sizeof p) != 0 ||
          std::memcmp(&model.spring_gamma[s], &model.spring_gamma[body.first_spring], sizeof(double)) != 0) {
        model.body_springs_uniform[b] = 0;
        break;
      }
    }
  }

  // Adjacency in CSR form: per mass, the springs it is end a of, then those it is end b of.
  model.adj_offset.assign(n + 1, 0);
  std::vector<Index> a_count(n, 0);
  for (Index s = 0; s < ns; ++s) {
    ++model.adj_offset[model.spring_a[s] + 1];
    ++model.adj_offset[model.spring_b[s] + 1];
    ++a_count[model.spring_a[s]];
  }
  for (Index i = 0; i < n; ++i) model.adj_offset[i + 1] += model.adj_offset[i];
  model.adj_a_end.resize(n);
  for (Index i = 0; i < n; ++i) model.adj_a_end[i] = model.adj_offset[i] + a_count[i];
  model.adj_mass.resize(model.adj_offset[n]);
  model.adj_spring.resize(model.adj_offset[n]);
  {
    std::vector<Index> fill_a(model.adj_offset.begin(), model.adj_offset.end() - 1);
    std::vector<Index> fill_b(model.adj_a_end.begin(), model.adj_a_end.end());
    for (Index s = 0; s < ns; ++s) {
      const Index a = model.spring_a[s], b = model.spring_b[s];
      model.adj_mass[fill_a[a]] = b;
      model.adj_spring[fill_a[a]++] = s;
      model.adj_mass[fill_b[b]] = a;
      model.adj_spring[fill_b[b]++] = s;
    }
  }

  if (model.integrator == Integrator::kSymplectic) {
    const double safety = scene.solver.substep_safety;
    if (!(safety > 0.0 && safety <= 1.0)) {
      throw std::invalid_argument("solver.substep_safety must be in (0, 1]");
    }
    model.stability = stability_bound(model, safety);
    const int required = model.stability.substeps_required;
    if (required > scene.solver.max_substeps) {
      throw std::invalid_argument(
          "the symplectic integrator needs " + std::to_string(required) +
          " substeps per tick for this scene (stability bound: w_max = " +
          std::to_string(model.stability.omega_max_rad_per_s) + " rad/s, beta_max = " +
          std::to_string(model.stability.damping_max_per_s) + " 1/s, safety " +
          std::to_string(safety) + "), more than solver.max_substeps = " +
          std::to_string(scene.solver.max_substeps) +
          "; set solver.integrator: implicit, or raise solver.max_substeps");
    }
    if (scene.solver.substeps > 0) {
      const int stable = model.stability.substeps_stable;
      if (scene.solver.substeps < stable && !scene.solver.allow_unstable) {
        throw std::invalid_argument("solver.substeps = " + std::to_string(scene.solver.substeps) +
                                    " is below the stability limit of this scene (" +
                                    std::to_string(stable) +
                                    " substeps per tick); use 0 (derived from the bound) or more");
      }
      model.substeps = scene.solver.substeps;
    } else {
      model.substeps = required;
    }
  } else {
    model.stability = stability_bound(model, 1.0);
    model.substeps = 1;
  }
}

// For every mass i the bound on its share of the stiffness, 2 lambda_max(sum_s k_s u_s u_s^T) over
// the springs s at i (rest directions; k1, the stiffest branch), plus the tool contact
// allowance (doubled: a spring between two masses) and a coupling (once: a spring to a point);
// then w_i^2 = that / m_i. The damping rate beta_i the same way with gamma and the dampers.
// x^T K x = sum_s k (u.(x_a - x_b))^2 <= 2 sum_i x_i^T D_i x_i bounds every mode: w^2 <= max w_i^2
// (docs/model.md, "Stability bound").
StabilityBound stability_bound(const Model& model, double safety) {
  StabilityBound out;
  const Index n = model.mass_count();
  const bool tools = !model.tools.empty();
  std::vector<double> anchor_k(n, 0.0), anchor_c(n, 0.0);
  // The friction's stick spring-damper joins a point of a body's face (its three masses, by
  // barycentric weights b_j) to the handle's centroid (each handle mass by 1 / n_h): with w_i
  // those weights and S = sum |w_i|, k (sum w_i x_i)^2 <= S k sum |w_i| x_i^2 (Cauchy-Schwarz).
  // Inside the face S = 2: a body's mass takes at most 2 k (share 1 below, doubled as every
  // share), a handle mass 2 k / n_h; the share 2 / n_h leaves room for an anchor's weights beyond
  // its face (S up to 4), and the tool's other masses take none. Charged to every tool mass, as
  // before, the damper set the demo's substeps: 14 instead of 9.
  std::vector<double> friction_share(model.friction_anchor_count() > 0 ? n : 0, 1.0);
  for (const Model::Tool& t : model.tools) {
    for (Index i : t.handle) {
      anchor_k[i] += t.k_per_mass;
      anchor_c[i] += t.c_per_mass;
    }
    if (friction_share.empty()) continue;
    const BodyInfo& tb = model.bodies[t.body];
    for (Index i = tb.first_mass; i < tb.first_mass + tb.mass_count; ++i) friction_share[i] = 0.0;
    for (Index i : t.handle) friction_share[i] = 2.0 / static_cast<double>(t.handle.size());
  }
  double w2_max = 0.0, beta_max = 0.0;
  for (Index i = 0; i < n; ++i) {
    Mat3 k = Mat3::Zero(), c = Mat3::Zero();
    for (Index e = model.adj_offset[i]; e < model.adj_offset[i + 1]; ++e) {
      const Index s = model.adj_spring[e];
      Vec3 u = model.initial_position_m[model.spring_b[s]] - model.initial_position_m[model.spring_a[s]];
      const double l = u.norm();
      if (l > 0.0) u /= l;
      k += model.spring_params[s].k1 * (u * u.transpose());
      c += model.spring_gamma[s] * (u * u.transpose());
    }
    Eigen::SelfAdjointEigenSolver<Mat3> ek(k, Eigen::EigenvaluesOnly), ec(c, Eigen::EigenvaluesOnly);
    double lk = ek.eigenvalues().maxCoeff(), lc = ec.eigenvalues().maxCoeff();
    if (tools) {
      lk += kToolContactsPerMass * model.tool_contact_k;
      lc += kToolContactsPerMass * model.tool_contact_c;
    }
    if (!friction_share.empty()) {  // the stick spring-damper (above)
      lk += friction_share[i] * model.friction_k;
      lc += friction_share[i] * model.friction_c;
    }
    const double w2 = (2.0 * lk + anchor_k[i]) * model.inv_mass[i];
    const double beta = (2.0 * lc + anchor_c[i]) * model.inv_mass[i];
    if (w2 > w2_max) {
      w2_max = w2;
      out.limiting_mass = i;
    }
    beta_max = std::max(beta_max, beta);
  }
  out.omega_max_rad_per_s = std::sqrt(w2_max);
  out.damping_max_per_s = beta_max;
  // Symplectic Euler on x'' = -w^2 x - beta x' is stable for (h w)^2 + 2 h beta <= 4; with the
  // safety share s: (h w)^2 + 2 h beta <= 4 s^2, so h <= (sqrt(beta^2 + 4 s^2 w^2) - beta) / w^2.
  auto h_for = [&](double s) {
    const double s2 = s * s;
    if (w2_max > 0.0) return (std::sqrt(beta_max * beta_max + 4.0 * s2 * w2_max) - beta_max) / w2_max;
    if (beta_max > 0.0) return 2.0 * s2 / beta_max;
    return std::numeric_limits<double>::infinity();
  };
  auto count_for = [&](double h) {
    const double ratio = model.dt_s / h;
    if (!std::isfinite(ratio) || ratio > 1e6) return std::numeric_limits<int>::max();
    return std::max(1, static_cast<int>(std::ceil(ratio * (1.0 - 1e-12))));
  };
  out.substep_limit_s = h_for(1.0);
  out.substeps_stable = count_for(out.substep_limit_s);
  out.substep_max_s = h_for(safety);
  out.substeps_required = count_for(out.substep_max_s);
  return out;
}

void allocate_scratch(const Model& model, int threads, Index chunk_masses, Scratch& w) {
  const Index n = model.mass_count();
  const Index ns = model.spring_count();
  const std::size_t bodies = model.bodies.size();
  w.threads = threads;
  w.chunk_masses = chunk_masses;
  w.mass_chunks = (n + chunk_masses - 1) / chunk_masses;

  w.free_dof.assign(n, 1.0);
  w.inv_mass_eff = model.inv_mass;
  w.body_held.assign(bodies, 0);
  w.body_com_driven.assign(bodies, 0);
  w.body_drive_dv.assign(bodies, Vec3::Zero());
  w.mass_spring_count.assign(n, 0);
  for (Index i = 0; i < n; ++i) {
    w.mass_spring_count[i] = static_cast<std::uint8_t>(model.adj_offset[i + 1] - model.adj_offset[i]);
  }

  w.spring_force.assign(4 * static_cast<std::size_t>(ns), 0.0);
  if (model.integrator == Integrator::kImplicit) {
    w.spring_kx.assign(ns, 0.0);
    w.spring_ky = w.spring_kz = w.spring_kx;
    w.spring_block.assign(ns, Scratch::Block{});
  }
  w.broken_scratch.assign(ns, 0);
  w.range_count.assign(static_cast<std::size_t>(threads), Scratch::RangeCount{});

  w.ext_force.assign(n, Vec3::Zero());
  if (model.integrator == Integrator::kImplicit) {
    w.ext_rhs.assign(n, Vec3::Zero());
    w.ext_precond.assign(n, std::array<double, 6>{});
  }
  std::size_t handles = 0;
  for (const Model::Tool& t : model.tools) handles += t.handle.size();
  w.handle_target0_m.assign(handles, Vec3::Zero());
  w.handle_target1_m = w.handle_target_velocity = w.handle_target0_m;
  w.wrench_force_sum.assign(model.tools.size(), Vec3::Zero());
  w.wrench_torque_sum = w.wrench_force_sum;
  w.wrench.assign(model.tools.size(), ToolWrench{});

  // Contact list: at most max_pairs_per_mass pairs per mass (pairs past it are dropped and
  // counted), the same for pairs with a tool mass.
  const std::size_t capacity = static_cast<std::size_t>(model.max_pairs_per_mass) * n + 16;
  w.list_capacity = capacity;
  const std::size_t T = static_cast<std::size_t>(threads);
  const std::uint32_t buckets = next_pow2(std::max<std::uint32_t>(64, 2 * n));
  w.bucket_mask = buckets - 1;
  w.bucket_bits = 0;
  while ((1u << w.bucket_bits) < buckets) ++w.bucket_bits;
  w.block_map_mask = buckets - 1;
  // The dense grid of the contact list: a compact body's box has about one cell per mass, so 8 n
  // cells (at least 4096) hold it with room for the motion of its pieces.
  w.grid_capacity = std::max<std::size_t>(4096, 8 * static_cast<std::size_t>(n));
  for (ContactList& L : w.lists) {
    L.list_position.assign(n, Vec3::Zero());
    L.late_next.assign(n, Scratch::kNoMass);
    L.late_key.assign(n, 0);
    L.in_list.assign(n, 0);
    // The sorted masses and positions have room for a SIMD test's 3 lanes past the last (and x
    // for a spare slot).
    L.sorted_mass.assign(n + 4, 0);
    L.sorted_cell.assign(n, 0);
    L.sorted_pos.assign(n, Vec3::Zero());
    L.sorted_x.assign(n + 5, 0.0);
    L.sorted_y = L.sorted_z = L.sorted_x;
    L.sorted_of.assign(n, 0);
    L.grid_start.assign(w.grid_capacity + 2, 0);
    L.late_head.assign(buckets, Scratch::kNoMass);
    L.list_pairs.assign(T * capacity, IndexPair{});
    L.tool_list_pairs.assign(model.tools.empty() ? 0 : T * capacity, IndexPair{});
    L.mass_block.assign(n, Scratch::kNoMass);
    L.block_key.assign(n, 0);
    L.block_bounds.assign(8 * static_cast<std::size_t>(n), 0.0);
    L.block_map_id.assign(buckets, Scratch::kNoMass);
    L.block_map_key.assign(buckets, 0);
    L.block_nbr_offset.assign(n + 1, 0);
    L.block_nbr.assign(13 * static_cast<std::size_t>(n), 0);
    L.conn.assign(ns, 0);
    L.pending_breaks.assign(ns, 0);
  }
  w.live_list = 0;
  w.building = false;
  w.cand_mass.assign(n, 0);
  w.cand_key.assign(n, 0);
  w.cand_cell.assign(n, 0);
  w.hidden_x.assign(static_cast<std::size_t>(threads), std::vector<double>(n + 5, 0.0));
  w.hits.assign(static_cast<std::size_t>(threads), std::vector<Index>(n + 4, 0));
  w.stamp.assign(static_cast<std::size_t>(threads), std::vector<std::uint32_t>(n + 1, 0));
  w.stamp_epoch.assign(static_cast<std::size_t>(threads), 0);
  w.pairs.assign(capacity, ContactPair{});
  w.in_contact.assign(n, 0);
  w.thread_bounds.assign(T, std::vector<double>(8 * static_cast<std::size_t>(n), 0.0));
  for (auto& tb : w.thread_bounds) {
    for (std::size_t k = 0; k < tb.size(); k += 8) {
      for (int j = 0; j < 4; ++j) {
        tb[k + j] = Scratch::kInf;
        tb[k + 4 + j] = -Scratch::kInf;
      }
    }
  }
  const double trigger = 0.45 * model.contact_skin_m;  // under half the skin (docs/model.md)
  w.list_trigger2_m2 = trigger * trigger;
  // A spread build needs a skin to outlive the list it replaces, and substeps: implicit Euler's
  // one step a tick moves the masses a whole tick between two looks at the list.
  w.build_substeps =
      model.contact_skin_m > 0.0 && model.integrator == Integrator::kSymplectic ? model.contact_build_substeps : 1;
  w.list_dirty = true;
  w.tool_springs.assign(model.tools.empty() ? 0 : capacity, ContactPair{});
  w.tool_spring_block.assign(w.tool_springs.size(), Scratch::Block{});

  if (model.integrator == Integrator::kImplicit) {
    w.force.assign(n, Vec3::Zero());
    w.rhs = w.dv = w.r = w.z = w.p = w.ap = w.w = w.force;
    w.precond.assign(n, std::array<double, 6>{});
    w.diag_mass.resize(n);
    std::vector<double> extra(n, 0.0);
    for (const Model::Tool& t : model.tools) {
      for (Index i : t.handle) extra[i] = model.dt_s * t.c_per_mass + model.dt_s * model.dt_s * t.k_per_mass;
    }
    for (Index i = 0; i < n; ++i) w.diag_mass[i] = model.mass_kg[i] + extra[i];
  }
  w.partial.assign(std::max<Index>(1, w.mass_chunks), Scratch::Partial{});
  w.segment_offset.assign(w.mass_chunks + 1, 0);
  w.segments.clear();
  for (Index c = 0; c < w.mass_chunks; ++c) {
    w.segment_offset[c] = static_cast<Index>(w.segments.size());
    const Index m0 = c * chunk_masses, m1 = std::min(n, m0 + chunk_masses);
    for (Index i = m0; i < m1;) {
      const Index b = model.body_of_mass[i];
      const BodyInfo& body = model.bodies[b];
      const Index e = std::min(m1, body.first_mass + body.mass_count);
      w.segments.push_back({b, i, e});
      i = e;
    }
  }
  w.segment_offset[w.mass_chunks] = static_cast<Index>(w.segments.size());
  w.segment_rsum.assign(w.segments.size(), Vec3::Zero());
  w.segment_msum.assign(w.segments.size(), 0.0);
  w.body_correction.assign(bodies, Vec3::Zero());
  w.body_corrected.assign(bodies, 0);

  w.broken_events.assign(ns, 0);
  w.broken_event_count = 0;
  w.fragment_root.assign(n, 0);
  w.fragment_size.assign(n, 0);
  w.body_fragments.assign(bodies, 0);
  w.body_largest_fragment.assign(bodies, 0);
  w.body_debris.assign(bodies, 0);
  w.frag_mark.assign(n, 0);
  w.frag_epoch = 0;
  w.frag_queue.assign(n, 0);
  w.frag_queue2.assign(n, 0);
  w.body_recount.assign(bodies, 0);

  w.cell_material.assign(model.cell_count(), 0);
  w.face_surface_side.assign(model.face_count(), 0);
  w.surface_tri.assign(model.face_count(), SurfaceTriangle{});
  {
    const bool friction = model.friction_anchor_count() > 0;
    const std::size_t nb = friction ? model.bodies.size() : 0;
    w.friction_touched.assign(friction ? model.face_count() : 0, 0);
    w.friction_normal.assign(nb, Vec3::Zero());
    w.friction_moment.assign(nb, Vec3::Zero());
    w.friction_weight.assign(nb, 0.0);
    w.friction_first.assign(nb, 0);
    w.friction_count.assign(nb, 0);
  }
  {
    bool surface_tool = false;
    for (const Model::Tool& t : model.tools) surface_tool = surface_tool || t.surface;
    const std::size_t nt = surface_tool ? model.tools.size() : 0;
    const std::size_t nm = surface_tool ? static_cast<std::size_t>(n) : 0;
    w.tool_capsule.assign(nt, Scratch::ToolCapsule{});
    w.tool_cand.assign(nt * model.face_count(), 0);
    w.tool_cand_count.assign(nt, 0);
    w.tool_cand_ends.assign(2 * nt, Vec3::Zero());
    w.tool_cand_mass.assign(nm, 0);
    w.tool_cand_mass_at.assign(nm, Vec3::Zero());
    w.tool_cand_mark.assign(nm, 0);
    w.tool_cand_mass_count = 0;
    w.tool_cand_valid = false;
  }
  w.surface_count = 0;
  w.surface_changed = true;
}

}  // namespace kudaku::core
