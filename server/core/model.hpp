// The Model: what does not change after a World is built (MuJoCo's mjModel). Compiled from a
// SceneDesc by compile_model (core/model_compile.cpp); the mutable part is core::State.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/scene.hpp"
#include "core/spring_law.hpp"
#include "core/types.hpp"

namespace kudaku::core {

struct BodyInfo {
  Index first_mass = 0;
  Index mass_count = 0;
  Index first_spring = 0;
  Index spring_count = 0;
  Material material;
};

/// The stability bound of symplectic Euler for the scene (docs/model.md, "Stability bound"):
/// the largest angular frequency and damping rate any mode can have, from each mass's springs,
/// tool coupling and tool contact allowance, and the substep length and count that follow.
struct StabilityBound {
  double omega_max_rad_per_s = 0.0;    ///< w_max: sqrt of the bound on the stiffness per mass
  double damping_max_per_s = 0.0;      ///< beta_max: bound on the damping rate per mass
  double substep_limit_s = 0.0;        ///< the largest stable substep, (h w)^2 + 2 h beta = 4
  int substeps_stable = 1;             ///< ceil(dt / substep_limit_s): fewer are unstable
  double substep_max_s = 0.0;          ///< the largest substep at the safety share s
  int substeps_required = 1;           ///< ceil(dt / substep_max_s): what solver.substeps = 0 runs
  Index limiting_mass = 0;             ///< the mass with the largest w
};

/// What does not change after construction.
struct Model {
  double dt_s = 1e-3;
  Vec3 gravity_m_per_s2 = Vec3::Zero();
  FloorDesc floor;
  bool contact_enabled = true;
  double contact_distance_m = 0.0;
  double tool_contact_distance_m = 0.0;  // rest length of a tool contact spring
  double tool_contact_k = 0.0;           // [N/m]
  double tool_contact_c = 0.0;           // [N s/m]
  double tool_contact_thickness_m = 0.0; // surface contact: reach beyond the tool's capsule
  double contact_skin_m = 0.0;           // skin of the contact list
  int contact_build_substeps = 1;        // substeps a list build is spread over
  int max_pairs_per_mass = 8;
  SolverDesc solver;
  ClassifierDesc classifier;
  /// The integrator and, for symplectic Euler, the substeps per tick (1 for implicit).
  Integrator integrator = Integrator::kSymplectic;
  int substeps = 1;
  StabilityBound stability;

  std::vector<BodyInfo> bodies;
  std::vector<std::string> body_names;   // cold
  std::vector<double> mass_kg;           // per mass
  std::vector<double> inv_mass;          // per mass
  std::vector<Vec3> initial_position_m;  // per mass: where the scene put it (shape change)
  std::vector<std::uint8_t> driven;      // per mass: 1 for a drive's handle mass
  std::vector<std::uint64_t> drive_release_tick;  // per body: the tick its drive lets go
  std::vector<std::uint8_t> drive_center_of_mass; // per body: 1 for a centre-of-mass drive
  std::vector<Vec3> drive_velocity_m_per_s;       // per body: a centre-of-mass drive's velocity
  std::vector<Index> body_of_mass;       // per mass
  std::vector<Index> spring_a, spring_b; // per spring, a < b, both in the same body
  std::vector<SpringParams> spring_params;
  std::vector<double> spring_gamma;
  std::vector<double> spring_initial_yield_ratio;
  // Per body: 1 when all its springs have the same spring_params and spring_gamma (a body's
  // springs share its material), so the spring pass broadcasts them instead of reading them per
  // spring.
  std::vector<std::uint8_t> body_springs_uniform;
  struct Tool {
    Index body = 0;
    std::vector<Index> handle;           // handle masses
    std::vector<Vec3> handle_offset_m;   // their positions in the body frame
    double k_per_mass = 0.0;             // [N/m]
    double c_per_mass = 0.0;             // [N s/m]
    double max_force_n = 0.0;            // the coupling's total force limit [N]; 0: none
    // The surface contact (core/contact_tool_surface.cpp): the capsule (a sphere: p0 = p1) the tool
    // was carved from, carried rigidly by the tool's handle masses (the rigid motion that fits them
    // best, Kabsch), where the contact's reaction acts. Its masses are
    // [first_mass, first_mass + mass_count); the fit's masses are fit_mass (the handle, or all the
    // tool's masses when the handle's lie on a line), at rest fit_offset[j] from their centroid
    // rest_centroid; the capsule's axis runs from rest_p0 to rest_p1 (world, the scene's
    // placement). false: the tool's masses touch bodies through the mass contact springs (a tool
    // of another shape, implicit Euler, or contact.tool_surface: false).
    bool surface = false;
    Index first_mass = 0, mass_count = 0;
    Vec3 rest_centroid = Vec3::Zero(), rest_p0 = Vec3::Zero(), rest_p1 = Vec3::Zero();
    double radius_m = 0.0;
    std::vector<Index> fit_mass;
    std::vector<Vec3> fit_offset;
  };
  std::vector<Tool> tools;
  std::vector<std::int32_t> tool_of_body;  // per body: tool index, or -1

  // Friction of the surface contact (core/contact_tool_surface.cpp, docs/model.md, "Friction"):
  // per tool t and body b, at t * bodies.size() + b, the pair's static and dynamic coefficients
  // (the larger of the two materials' each). Empty when no tool contact has friction (no anchor,
  // no state: the frictionless contact as it was). The stick spring's stiffness and damping
  // (contact.tool_stiffness and contact.tool_damping), the slip over which the limit weakens from
  // mu_s to mu_d (per body, kFrictionSlipRatio L) and the time it takes to heal back while stuck.
  std::vector<double> friction_static, friction_dynamic;
  std::vector<double> friction_slip_m;     // per body
  double friction_k = 0.0;                 // [N/m]
  double friction_c = 0.0;                 // [N s/m]
  double friction_heal_s = 0.0;            // [s]
  static constexpr double kFrictionSlipRatio = 0.1;
  static constexpr double kFrictionHealS = 0.05;
  Index friction_anchor_count() const { return static_cast<Index>(friction_static.size()); }

  // Adjacency (CSR): for mass i, entries [adj_offset[i], adj_offset[i+1]) hold a neighbour mass
  // and the spring joining them: first the springs whose end a is i (to [adj_a_end[i])), then
  // those whose end b is i, each group in ascending spring order. The force on i is summed in
  // exactly this order (+ for the a group, - for the b group), whatever the thread count.
  std::vector<Index> adj_offset, adj_a_end, adj_mass, adj_spring;

  // Body surfaces (core/surface.cpp, docs/model.md, "Body surfaces"): the cells of every body's
  // tiling by tetrahedra and octahedra, their edges (springs) and faces, and per spring the cells
  // it is an edge of. A face's masses are ordered so that their normal (m1 - m0) x (m2 - m0)
  // points away from face_cell[f][0]; face_cell[f][1] is the cell on its other side, or kNoCell.
  static constexpr Index kNoCell = ~Index{0};
  std::vector<Index> cell_edge_offset, cell_edge;   // CSR: a cell's springs (6 or 12)
  std::vector<Index> cell_face_offset, cell_face;   // CSR: a cell's faces (4 or 8)
  std::vector<std::array<Index, 3>> face_mass;
  std::vector<std::array<Index, 2>> face_cell;
  std::vector<Index> spring_cell_offset, spring_cell;  // CSR: the cells a spring is an edge of
  std::vector<double> body_face_area_m2;            // per body: a face's rest area, sqrt(3)/4 L^2
  std::vector<double> body_spacing_m;               // per body: L

  Index cell_count() const { return static_cast<Index>(cell_edge_offset.empty() ? 0 : cell_edge_offset.size() - 1); }
  Index face_count() const { return static_cast<Index>(face_mass.size()); }
  Index mass_count() const { return static_cast<Index>(mass_kg.size()); }
  Index spring_count() const { return static_cast<Index>(spring_a.size()); }
  bool is_tool_mass(Index i) const { return tool_of_body[body_of_mass[i]] >= 0; }
};

struct State;

/// Builds the Model and the initial State of a scene (core/model_compile.cpp). Throws
/// std::invalid_argument for a scene it cannot build (dt not positive; a symplectic scene whose
/// stability bound needs more than solver.max_substeps substeps, or more than a fixed
/// solver.substeps).
void compile_model(const SceneDesc& scene, Model& model, State& state);

/// The symplectic Euler stability bound of a compiled model, with the safety share s
/// (docs/model.md, "Stability bound").
StabilityBound stability_bound(const Model& model, double safety);

}  // namespace kudaku::core
