// The world: an immutable Model built from a SceneDesc (core/model.hpp), the mutable State
// (core/state.hpp), and one step.
//
// step() runs the phases of docs/model.md, "One step". Symplectic Euler (the default): N substeps
// of tool forces -> spring forces with the return mapping -> integrate with the floor -> contact
// (list, narrow phase, resolution); then the return mapping at the final positions and the
// fragments. Implicit Euler: forces and Jacobians -> CG solve -> integrate -> contact -> return
// mapping -> fragments. Each phase has its own file (core/forces.cpp, integrate_symplectic.cpp,
// integrate_implicit.cpp, contact_broad.cpp, contact_narrow.cpp, contact_resolve.cpp,
// plasticity.cpp, fragments.cpp, tool.cpp) and works on the scratch data of core/scratch.hpp.
// Everything is allocated in the constructor; step() never allocates and never throws.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "core/classify.hpp"
#include "core/model.hpp"
#include "core/scene.hpp"
#include "core/spring_law.hpp"
#include "core/state.hpp"
#include "core/types.hpp"

namespace kudaku::core {

class WorkerPool;
struct Scratch;

/// How a World runs its step. The results do not depend on `threads`: every spring's force is
/// computed on its own and every mass sums its springs in the fixed order of Model::adj_*; sums
/// over masses (CG's dot products) are formed per chunk of masses, chunks whose size depends on
/// the mass count only (World::chunk_masses()), and combined in chunk order. So any thread count
/// gives bit-identical states.
struct WorldOptions {
  /// Threads that step the world, the caller's included (1: the caller only; no worker thread).
  int threads = 1;
  /// Below this many masses a step runs on the calling thread only, whatever `threads` is: the
  /// fork-join overhead would cost more than the second thread saves (docs/performance.md,
  /// "Threads and lattice size").
  Index parallel_min_masses = 1000;
  /// Called once on each worker thread, before it takes any work and before the World's
  /// constructor returns (e.g. to set SCHED_FIFO or the CPU affinity). Not called on the calling
  /// thread, and not at all when no worker is started (threads = 1, or fewer masses than
  /// parallel_min_masses).
  std::function<void()> on_worker_start;
  /// How long a waiting thread (a worker between phases and steps, the caller waiting for the
  /// workers) spins before it sleeps [us]. Longer spins save the wake-up latency (tens of
  /// microseconds on a VM) when a step's one-thread parts are long, or between steps when the
  /// workers have cores of their own; shorter spins leave a shared core to others sooner.
  int worker_spin_us = 200;
  /// The tool's surface contact looks only at the triangles gathered near each capsule (true), or
  /// scans every surface triangle each substep (false). Both give the same result bit for bit;
  /// false is the reference the tests and benchmarks compare with.
  bool tool_broad_phase = true;
};

/// The coupling's reaction on the device after a step: what the device should render before any
/// clamping (world frame; torque about the commanded position). With symplectic Euler it is the
/// mean over the step's substeps (the momentum the coupling exchanged, over dt).
struct ToolWrench {
  Vec3 force_n = Vec3::Zero();
  Vec3 torque_nm = Vec3::Zero();
  Index contacts = 0;  ///< tool contact springs of the tool's masses in compression this step
};

/// Per-phase timing and counters of the last step (one tick); times and counts are sums over its
/// substeps unless noted.
///   forces_us      symplectic: tool forces and the spring pass (with the return mapping);
///                  implicit: forces, Jacobians and the preconditioner
///   solve_us       implicit: the CG solve (symplectic solves nothing: 0)
///   integrate_us   velocities and positions with the floor
///   tool_contact_us  the tool's surface contact (with its broad phase and friction; a part of
///                  forces_us)
///   contact_us     contact list (when rebuilt), narrow phase and resolution
///   plasticity_us  the return mapping at the step's final positions
///   fragments_us   whether the breaks split a body (the recount itself runs when the fragments
///                  are asked for: World::fragment_of_mass, body_stats)
struct StepProfile {
  double forces_us = 0, solve_us = 0, integrate_us = 0, contact_us = 0, plasticity_us = 0,
         fragments_us = 0, total_us = 0, tool_contact_us = 0;
  int substeps = 0;               ///< substeps of this step (1 for implicit)
  int cg_iterations = 0;          ///< implicit: CG iterations (symplectic: 0)
  double cg_relative_residual = 0;
  Index contact_candidates = 0;   ///< surface masses in the contact list (at its build, and since)
  Index contact_list_pairs = 0;   ///< pairs in the contact list (contact distance + skin)
  Index contact_list_builds = 0;  ///< times the contact list was rebuilt in this step
  Index contact_list_spread = 0;  ///< builds spread over substeps that went live in this step
  Index contact_pairs = 0;        ///< pairs closer than d_c, not joined by a spring
  Index contacts = 0;             ///< pairs resolved (one per mass and substep at most)
  Index contact_overflow = 0;     ///< pairs dropped for lack of capacity
  Index tool_contacts = 0;        ///< tool contact springs in compression (last substep)
  Index tool_surface_contacts = 0;    ///< surface triangles the tools pressed (sum over substeps)
  Index tool_contact_candidates = 0;  ///< triangles the broad phase gave (sum over substeps)
  Index tool_contact_gathers = 0;     ///< times the broad phase gathered its lists
  Index floor_contacts = 0;       ///< masses put back on the floor
  Index springs_yielded = 0;      ///< return mappings that hardened a spring
  Index springs_broken = 0;
};

/// One triangle of a body's surface (World::surface, docs/model.md, "Body surfaces"): its three
/// masses, counter-clockwise seen from outside (the normal (x1 - x0) x (x2 - x0) points out of the
/// body), and its face of the lattice's tiling (a stable id: the list is sorted by it).
struct SurfaceTriangle {
  std::array<Index, 3> mass{};
  Index face = 0;
};

/// Measured state of one original body.
struct BodyStats {
  Index masses = 0;
  Index springs = 0;
  Index broken = 0;
  Index yielded = 0;             ///< springs that yielded at least once (broken or not)
  Index fragments = 0;           ///< connected components, single masses (debris) included
  Index debris = 0;              ///< masses with no spring left
  Index largest_fragment = 0;    ///< masses in the largest component
  double broken_fraction = 0;
  double yielded_fraction = 0;
  double largest_fragment_share = 0;
  Outcome outcome = Outcome::kStability;
  Vec3 center_of_mass_m = Vec3::Zero();
  Vec3 velocity_m_per_s = Vec3::Zero();   ///< of the centre of mass
  Vec3 bounds_min_m = Vec3::Zero();       ///< axis-aligned bounds of the masses
  Vec3 bounds_max_m = Vec3::Zero();
  /// Shape change (docs/model.md, "Outcome classes"): the RMS distance of the largest fragment's
  /// masses from their initial positions after the best rigid motion (Kabsch) [m], and that as a
  /// share of the body's initial radius of gyration `size_m`.
  double shape_change_m = 0;
  double shape_change = 0;
  double size_m = 0;
};

class World {
 public:
  /// Throws std::invalid_argument for a scene it cannot step (see compile_model).
  explicit World(const SceneDesc& scene, const WorldOptions& options = {});
  ~World();
  World(World&&) noexcept;
  World& operator=(World&&) noexcept;

  /// Mass chunks, the unit of the sums over masses: at least kMinChunkMasses masses each and at
  /// most kMaxChunks of them. Their size depends on the mass count only, so results do not depend
  /// on the thread count.
  static constexpr Index kMinChunkMasses = 256;
  static constexpr Index kMaxChunks = 8;
  Index chunk_masses() const { return chunk_masses_; }

  /// Advance by exactly dt. Never allocates, never throws.
  void step();

  /// Command the pose of tool `tool` (an index into model().tools) for the next step. A tool not
  /// commanded keeps its last pose. Never allocates.
  void set_tool_target(Index tool, const Vec3& position_m, const Quat& orientation);
  const ToolWrench& tool_wrench(Index tool) const;

  const Model& model() const { return model_; }
  const State& state() const { return state_; }
  /// Restores a saved state: every field of KUDAKU_STATE_FIELDS, with sizes that match the model
  /// (std::invalid_argument names the first that does not). Stepping on from it gives the same
  /// bits as stepping on from the world it was saved from.
  void set_state(const State& s);
  const StepProfile& profile() const { return profile_; }

  /// Springs broken in the last step, in ascending index order.
  std::span<const Index> broken_last_step() const;
  /// Fragment label of each mass: the smallest mass index of its connected component. Fragments
  /// never influence a step: after breaks that may have split a body it is recounted here (or in
  /// body_stats), when asked for, not in step(). Never allocates.
  std::span<const Index> fragment_of_mass() const;

  /// The surfaces of all bodies (tools included) after the last step: every face of the lattice's
  /// cells with material on one side only, sorted by face id (so by body). Kept current as springs
  /// break: a break exposes the faces behind it, and every fragment has its own closed surface.
  /// A piece with no whole cell (a single mass, a chain of springs) has no surface. Never
  /// allocates.
  std::span<const SurfaceTriangle> surface() const;

  /// Never allocates (it may recount the fragments, see fragment_of_mass).
  BodyStats body_stats(Index body) const;
  double kinetic_energy_j() const;
  double elastic_energy_j() const;
  Vec3 linear_momentum() const;
  /// Springs still connected at mass i.
  std::uint8_t spring_count_at(Index i) const;
  /// Whether mass i is held by a drive in the coming step.
  bool held_by_drive(Index i) const;
  bool all_finite() const;

  /// Threads the world was built with (WorldOptions::threads).
  int threads() const;
  /// Threads a step uses: threads(), or 1 below WorldOptions::parallel_min_masses.
  int step_threads() const { return step_threads_; }

 private:
  void refresh_drives();

  Model model_;
  State state_;
  StepProfile profile_;
  WorldOptions options_;
  std::unique_ptr<WorkerPool> pool_;
  std::unique_ptr<Scratch> scratch_;
  int step_threads_ = 1;
  Index chunk_masses_ = kMinChunkMasses;
};

}  // namespace kudaku::core
