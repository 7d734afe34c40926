// The world: an immutable Model built from a SceneDesc, the mutable State, and one step.
//
// step() runs the phases of docs/model.md, "One step": forces and Jacobians -> implicit solve
// (preconditioned CG, capped) -> integrate -> floor and mass-mass contacts -> plasticity and
// breaks -> fragments. Everything is allocated in the constructor; step() never allocates.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/classify.hpp"
#include "core/scene.hpp"
#include "core/spring_law.hpp"
#include "core/types.hpp"

namespace kudaku::core {

class WorkerPool;

/// How a World runs its step. The results do not depend on `threads`: work is split in chunks of
/// sizes that depend on the mass count only (World::chunk_masses(), with the springs whose lower
/// mass is in them) and every sum is formed per chunk and combined in chunk order, so any thread
/// count gives bit-identical states.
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
};

struct BodyInfo {
  Index first_mass = 0;
  Index mass_count = 0;
  Index first_spring = 0;
  Index spring_count = 0;
  Material material;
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
  SolverDesc solver;
  ClassifierDesc classifier;

  std::vector<BodyInfo> bodies;
  std::vector<std::string> body_names;   // cold
  std::vector<double> mass_kg;           // per mass
  std::vector<double> inv_mass;          // per mass
  std::vector<std::uint8_t> driven;      // per mass: 1 for a drive's handle mass
  std::vector<std::uint64_t> drive_release_tick;  // per body: the tick its drive lets go
  std::vector<Index> body_of_mass;       // per mass
  std::vector<Index> spring_a, spring_b; // per spring, a < b, both in the same body
  std::vector<SpringParams> spring_params;
  std::vector<double> spring_gamma;
  std::vector<double> spring_initial_yield_ratio;
  struct Tool {
    Index body = 0;
    std::vector<Index> handle;           // handle masses
    std::vector<Vec3> handle_offset_m;   // their positions in the body frame
    double k_per_mass = 0.0;             // [N/m]
    double c_per_mass = 0.0;             // [N s/m]
  };
  std::vector<Tool> tools;
  std::vector<std::int32_t> tool_of_body;  // per body: tool index, or -1

  // Adjacency (CSR): for mass i, entries [adj_offset[i], adj_offset[i+1]) hold a neighbour mass
  // and the spring joining them.
  std::vector<Index> adj_offset, adj_mass, adj_spring;

  Index mass_count() const { return static_cast<Index>(mass_kg.size()); }
  Index spring_count() const { return static_cast<Index>(spring_a.size()); }
};

/// Every value that changes; a State can be copied, compared and hashed.
struct State {
  std::uint64_t tick = 0;
  std::vector<Vec3> position_m;
  std::vector<Vec3> velocity_m_per_s;
  std::vector<double> spring_yield_ratio;
  std::vector<double> spring_plastic_m;
  std::vector<std::uint8_t> spring_connected;
  /// 1 when the spring hardened in the last step: it sits on its yield point, so while it keeps
  /// lengthening the implicit solve uses its plastic tangent k2.
  std::vector<std::uint8_t> spring_loading;
  /// The last step's velocity change, the CG warm start of the next step.
  std::vector<Vec3> solver_warm_start;
  /// Per tool: the commanded pose for the coming step, and the one of the step before (their
  /// difference over dt is the commanded velocity).
  std::vector<Vec3> tool_target_position_m, tool_previous_position_m;
  std::vector<Quat> tool_target_orientation, tool_previous_orientation;
};

/// The coupling's reaction on the device after a step: what the device should render before any
/// clamping (world frame; torque about the commanded position).
struct ToolWrench {
  Vec3 force_n = Vec3::Zero();
  Vec3 torque_nm = Vec3::Zero();
  Index contacts = 0;  ///< contacts the tool body's masses took part in this step
};

/// Per-phase timing and counters of the last step.
struct StepProfile {
  double forces_us = 0, solve_us = 0, integrate_us = 0, contact_us = 0, plasticity_us = 0,
         fragments_us = 0, total_us = 0;
  int cg_iterations = 0;
  double cg_relative_residual = 0;
  Index contact_candidates = 0;  ///< surface masses checked in the broad phase
  Index contact_pairs = 0;       ///< pairs closer than d_c, not joined by a spring
  Index contacts = 0;            ///< pairs resolved (one per mass at most)
  Index contact_overflow = 0;    ///< pairs dropped for lack of capacity
  Index floor_contacts = 0;
  Index springs_yielded = 0;
  Index springs_broken = 0;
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
};

class World {
 public:
  explicit World(const SceneDesc& scene, const WorldOptions& options = {});
  ~World();
  World(World&&) noexcept;
  World& operator=(World&&) noexcept;

  /// Mass chunks, the unit of the parallel phases: at least kMinChunkMasses masses each and at
  /// most kMaxChunks of them. Their size depends on the mass count only, so results do not depend
  /// on the thread count.
  static constexpr Index kMinChunkMasses = 256;
  static constexpr Index kMaxChunks = 8;
  Index chunk_masses() const { return chunk_masses_; }

  /// Advance by exactly dt. Never allocates.
  void step();

  /// Command the pose of tool `tool` (an index into model().tools) for the next step. A tool not
  /// commanded keeps its last pose. Never allocates.
  void set_tool_target(Index tool, const Vec3& position_m, const Quat& orientation);
  const ToolWrench& tool_wrench(Index tool) const { return tool_wrench_[tool]; }

  const Model& model() const { return model_; }
  const State& state() const { return state_; }
  /// For restoring a saved state; sizes must match the model. Tool contacts are found again in the
  /// first step after it (see set_state in world.cpp).
  void set_state(const State& s);
  const StepProfile& profile() const { return profile_; }

  /// Springs broken in the last step, in ascending index order.
  std::span<const Index> broken_last_step() const {
    return {broken_events_.data(), broken_event_count_};
  }
  /// Fragment label of each mass: the smallest mass index of its connected component.
  std::span<const Index> fragment_of_mass() const { return fragment_root_; }

  BodyStats body_stats(Index body) const;
  double kinetic_energy_j() const;
  double elastic_energy_j() const;
  Vec3 linear_momentum() const;
  /// Springs still connected at mass i.
  std::uint8_t spring_count_at(Index i) const { return mass_spring_count_[i]; }
  /// Whether mass i is held by a drive in the coming step.
  bool held_by_drive(Index i) const { return free_dof_[i] == 0.0; }
  bool all_finite() const;

  /// One spring's block alpha u u^T + beta I of the solve's matrix, packed for the CG loop.
  struct SpringBlock {
    std::uint32_t a3, b3, t3;  // 3 x (rows of a and b to read, row to write b's share to)
    double ux, uy, uz, alpha, beta;
  };
  using SpringBlockView = SpringBlock;

  /// Threads the world was built with (WorldOptions::threads).
  int threads() const;
  /// Threads a step uses: threads(), or 1 below WorldOptions::parallel_min_masses.
  int step_threads() const { return step_threads_; }

 private:
  void assemble();
  void solve();
  void integrate();
  void collide_masses();
  void update_springs();
  void update_fragments();
  void compute_tool_wrenches();
  void refresh_drives();
  void build_partition();

  // Phases run on the pool: fn(chunk) for every mass chunk (or spring chunk), each thread taking a
  // fixed contiguous range of chunks.
  template <class F>
  void for_chunks(Index chunk_count, F&& fn);
  // Parts of the step, per chunk.
  void assemble_springs(Index chunk);
  void assemble_masses(Index chunk);
  void matvec_springs(Index chunk, const double* in, bool first);
  void add_tool_blocks(const double* in);
  void update_springs_chunk(Index chunk);

  Model model_;
  State state_;
  StepProfile profile_;
  WorldOptions options_;
  std::unique_ptr<WorkerPool> pool_;
  int step_threads_ = 1;

  // Scratch, sized in the constructor.
  std::vector<Vec3> force_, rhs_, dv_, r_, z_, p_, ap_;
  std::vector<Vec3> w_;                   // A times a vector: n mass rows, then the cross-chunk rows
  std::vector<std::array<double, 6>> precond_;  // symmetric 3x3 inverse: xx, xy, xz, yy, yz, zz
  std::vector<double> free_dof_;          // per mass: 1 when the solve moves it, 0 when held
  std::vector<double> inv_mass_eff_;      // per mass: 0 when held (kinematic in contacts)
  std::vector<std::uint8_t> body_held_;   // per body: a drive holds it, or it is a tool
  std::vector<double> diag_extra_;        // per mass: h c + h^2 k of a tool coupling, else 0
  std::vector<double> diag_mass_;         // per mass: mass + diag_extra
  std::vector<ToolWrench> tool_wrench_;

  // Partition. Mass chunk c holds masses [c C, (c + 1) C), C = chunk_masses_, and owns the springs
  // whose lower mass a lies in it. A spring whose b lies in another chunk writes its share of A p
  // to its own row of w_ (a cross row, index n + slot); the chunk of b adds those rows to its
  // masses in a fixed order afterwards. So no two threads write one row, and every row is summed in
  // an order that does not depend on the thread count.
  Index mass_chunks_ = 0, chunk_masses_ = kMinChunkMasses;
  std::vector<Index> owned_offset_, owned_spring_;   // per mass chunk: owned springs (CSR)
  std::vector<Index> spring_target_;                 // per spring: row of b in w_ (b or n + slot)
  std::vector<Index> cross_offset_;                  // per mass chunk: its cross slots [begin, end)
  std::vector<Index> incoming_offset_;               // per mass chunk: cross rows added to it (CSR)
  std::vector<Index> incoming_mass_, incoming_row_;
  // Per cross row, from assemble_springs: b's share of a spring's force, right-hand-side term and
  // block (-f u, -h^2 kv, the 6 entries of the block).
  std::vector<std::array<double, 12>> cross_acc_;
  // A's spring blocks alpha u u^T + beta I of the active springs, packed per mass chunk for the CG
  // loop (row offsets already times 3). Springs without the geometric term (beta = 0: compressed)
  // fill the chunk's range from the front, the others from the back.

  // Internal blocks (b in the same chunk) in blocks_, cross blocks in cross_blocks_, each over the
  // chunk's range; a cross block stores its share to its own row instead of adding it.
  std::vector<SpringBlock> blocks_, cross_blocks_;
  std::vector<Index> internal_offset_;                    // per mass chunk: range in blocks_
  std::vector<Index> chunk_plain_end_, chunk_geo_begin_;  // per mass chunk, in blocks_
  std::vector<Index> cross_plain_end_, cross_geo_begin_;  // per mass chunk, in cross_blocks_
  // Tool contact springs of this step (from the last contact phase), applied on the calling thread.
  std::vector<SpringBlock> tool_blocks_;
  std::size_t tool_block_count_ = 0;
  // Per-chunk partial sums, one cache line per chunk.
  struct alignas(64) Partial {
    double s0, s1, s2;
    Index count0, count1;
  };
  std::vector<Partial> partial_;
  // Per (mass chunk, body) segments for the per-body residual sums of the momentum correction.
  struct Segment {
    Index body, begin, end;
  };
  std::vector<Segment> segments_;
  std::vector<Index> segment_offset_;     // per mass chunk
  std::vector<Vec3> segment_rsum_;
  std::vector<double> segment_msum_;
  std::vector<Vec3> body_correction_;     // per body: velocity correction of this step
  std::vector<std::uint8_t> body_corrected_;

  std::vector<std::uint8_t> mass_spring_count_;
  std::vector<Index> broken_events_;
  std::size_t broken_event_count_ = 0;
  std::vector<Index> broken_scratch_;     // per mass chunk: its breaks, in its owned range
  std::vector<Index> fragment_root_, fragment_size_;
  std::vector<Index> body_fragments_, body_largest_fragment_, body_debris_;
  double cg_alpha_ = 0.0, cg_beta_ = 0.0;

  // Contact broad phase (spatial hash with counting sort).
  struct ContactPair {
    double dist2;
    Index a, b;
  };
  std::vector<Index> cand_mass_;
  std::vector<Index> cand_chunk_offset_;  // per mass chunk: its first candidate
  std::vector<Vec3> cand_pos_;
  std::vector<std::uint32_t> cand_bucket_;
  std::vector<Index> bucket_start_, bucket_fill_, bucket_entries_;
  std::vector<ContactPair> pairs_;
  // Pairs with a tool mass found in the last contact phase: springs of the next solve.
  std::vector<ContactPair> tool_pairs_;
  std::size_t tool_pair_count_ = 0;
  std::vector<std::uint8_t> in_contact_;
  std::uint32_t bucket_mask_ = 0;
  bool has_driven_ = false;  // a drive or a tool: some body is not free
};

}  // namespace kudaku::core
