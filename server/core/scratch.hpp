// The scratch data of World::step (internal to core): every buffer a phase writes for another,
// sized once in the World's constructor (allocate_scratch) and never resized (MuJoCo's mjData
// arena, Box2D's step context). For each buffer: its shape, the phase that writes it and the
// phases that read it. "n" is the mass count, "ns" the spring count, "T" the threads of a step.
// Nothing here is part of the state: each buffer is either recomputed before it is read in every
// step, or (the contact list) a cache whose content never changes a result.
#pragma once

#include <array>
#include <limits>
#include <cstdint>
#include <vector>

#include "core/model.hpp"
#include "core/types.hpp"
#include "core/world.hpp"

namespace kudaku::core {

/// A contact pair of masses a < b and their squared distance.
struct ContactPair {
  double dist2;
  Index a, b;
};
/// A pair of masses a < b in the contact list.
struct IndexPair {
  Index a, b;
};

/// One contact list (contact_broad.cpp): every pair of surface masses not joined by a spring
/// within its contact distance plus the skin at list_position, and what keeps it complete.
/// The bounds of the candidates' displacements from list_position, per block of 4 x 4 x 4 cells
/// (of the last mass pass and the pushes since): a pair's distance differs from its listed one by
/// at most the diagonal of the bounds of the blocks of its two masses (a shift they share changes
/// none), so the list must be rebuilt when half the diagonal of the union of two neighbouring
/// blocks' bounds (or one block's) passes the trigger (0.45 skin), or half that of the union of
/// all blocks' bounds passes 1.4 r (blocks that were no neighbours: contact_broad.cpp).
struct ContactList {
  std::vector<Index> mass_block;                    // [n] a candidate's block, or kNoMass
  std::vector<std::uint64_t> block_key;             // [n] per block
  std::vector<double> block_bounds;                 // [8 n] per block: min x, y, z, -, max x, y, z, -
  std::vector<Index> block_map_id;                  // [map] open addressing: block id or kNoMass
  std::vector<std::uint64_t> block_map_key;         // [map]
  Index block_count = 0, built_blocks = 0;          // blocks; those of the build (the rest: late)
  std::vector<Index> block_nbr_offset, block_nbr;   // the build's blocks' half-shell neighbours (CSR)
  std::vector<Vec3> list_position;                  // [n] its positions (at the build; spread: predicted)
  // The dense grid of the build (contact_broad.cpp, grid_box): the box of the candidates' cells
  // with one cell of padding, at most grid_capacity cells (beyond, cells are clamped to the box),
  // z fastest; the candidates sorted by cell (mass order in a cell) with their mass, cell and
  // position; grid_start[c] is where cell c's candidates begin in that order.
  std::int64_t grid_lo[3] = {0, 0, 0};
  std::uint32_t grid_dim[3] = {3, 3, 3};
  std::vector<Index> grid_start;                    // [grid_capacity + 2]
  std::vector<Index> sorted_mass;                   // [n + 4] (3 spare: a SIMD test's lanes past the last)
  std::vector<std::uint32_t> sorted_cell;           // [n]
  std::vector<Vec3> sorted_pos;                     // [n]
  std::vector<double> sorted_x, sorted_y, sorted_z; // [n + 5] the same positions by axis (SIMD tests)
  std::vector<Index> sorted_of;                     // [n] a candidate's place in the sorted order
  Index cand_count = 0;
  // The pairs: thread t of a search writes from t * list_capacity on (thread 0 after the pairs
  // already found); each search appends the threads' pairs in order to the first list_capacity
  // entries (pairs past it are dropped: the same ones whatever the thread count or the slices).
  std::vector<IndexPair> list_pairs;                // [T * capacity] mass-mass pairs
  std::vector<IndexPair> tool_list_pairs;           // [T * capacity] pairs with a tool mass, (a, b) order
  std::size_t list_count = 0, tool_list_count = 0;
  Index list_overflow = 0;                          // pairs dropped by the build
  // Masses that became candidates since the build (a break took one of their 12 springs); they
  // were added to the list by a search at their list positions, and are searched by later ones.
  std::vector<Index> late_head;                     // [buckets] first late candidate of a bucket
  std::vector<Index> late_next;                     // [n] the next one in its bucket
  std::vector<std::uint64_t> late_key;              // [n] its cell key (at its list position)
  std::vector<std::uint8_t> in_list;                // [n] 1: a candidate of the build, or late
  Index late_count = 0;
  double list_r_mass = 0.0, list_r_tool = 0.0;      // pair radii of the build (with skin)
  double list_inv_cell = 0.0;
  // A build spread over substeps: the springs connected at its snapshot (its searches read these),
  // the candidates searched so far, and the springs broken since the snapshot (added to it when it
  // is done, as contact_list_after_breaks adds them to the live list).
  std::vector<std::uint8_t> conn;                   // [ns]
  const std::uint8_t* search_conn = nullptr;        // conn, or the state's while a build runs at once
  bool sorted = false;                              // the grid and the sorted candidates are made
  Index searched = 0;
  std::vector<Index> pending_breaks;                // [ns]
  std::size_t pending_count = 0;
};

struct Scratch {
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  static constexpr Index kNoMass = ~Index{0};
  // ---- Threads and chunks (World constructor) -----------------------------------------------
  int threads = 1;
  Index mass_chunks = 0;            // chunks of chunk_masses masses (the last may be shorter)
  Index chunk_masses = 256;

  // ---- Drives (refresh_drives, at construction, set_state and a drive's release tick) ----------
  std::vector<double> free_dof;           // [n] 1 when the mass follows its forces, 0 when held
  std::vector<double> inv_mass_eff;       // [n] 1/m, or 0 when held (kinematic in contacts)
  std::vector<std::uint8_t> body_held;    // [bodies] a drive holds part of it, or it is a tool
  bool any_held = false;                  // some body is held (a drive or a tool)
  // Centre-of-mass drives (drives.cpp -> the mass passes): per body, whether one acts in this
  // step, and the velocity change of this substep that brings the body's centre of mass to the
  // drive velocity (added to every mass of the body).
  std::vector<std::uint8_t> body_com_driven;  // [bodies]
  std::vector<Vec3> body_drive_dv;            // [bodies]
  bool any_com_driven = false;

  // ---- Springs per mass (breaks update it; read by the contact list: surface masses) -----------
  std::vector<std::uint8_t> mass_spring_count;  // [n] connected springs at each mass

  // ---- Spring pass -> mass pass (forces.cpp -> integrate_*.cpp) ------------------------------
  // Per spring a record x, y, z, 0: symplectic, its force on end a [N] (end b gets the negative;
  // broken: 0); implicit, the same in assembly, then each CG product's spring term B_s (p_a - p_b).
  std::vector<double> spring_force;  // [4 ns]
  // Implicit assembly only: h^2 (df_a/dx_b)(v_b - v_a) of each spring [kg m/s], and its block
  // alpha u u^T + beta I of the system matrix (u: the unit vector from a to b).
  std::vector<double> spring_kx, spring_ky, spring_kz;  // [ns]
  struct Block {
    double ux, uy, uz, alpha, beta;
  };
  std::vector<Block> spring_block;  // [ns]
  // Breaks found by a spring pass: thread range [b, e) writes its breaks from index b on
  // (each spring breaks once), counted in range_breaks; gathered into broken_events in order.
  std::vector<Index> broken_scratch;  // [ns]
  // Per thread range of the last parallel pass: where it began and what it counted (reset to
  // zero before each pass that uses it).
  struct alignas(64) RangeCount {
    Index begin = 0, breaks = 0, yields = 0, floor = 0, pairs = 0, overflow = 0;
  };
  std::vector<RangeCount> range_count;  // [T]
  bool use_avx2 = false;                // the CPU has AVX2: the spring kernel takes 4 at a time

  // ---- Tool forces (tool.cpp -> the mass passes) ----------------------------------------------
  // Forces of the tool contact springs and couplings of this substep [N], and for implicit their
  // right-hand-side terms and preconditioner blocks; written on the calling thread before the
  // mass pass, which reads them and clears them back to zero.
  std::vector<Vec3> ext_force;                      // [n]
  std::vector<Vec3> ext_rhs;                        // [n] implicit
  std::vector<std::array<double, 6>> ext_precond;   // [n] implicit
  bool ext_used = false;                            // some ext_* entry is not zero
  // Per tool handle mass (all tools in order): the coupling's target at the start and at the end
  // of the step and its velocity (tool_begin_step).
  std::vector<Vec3> handle_target0_m, handle_target1_m, handle_target_velocity;
  // Tool contact springs of this substep (implicit: of the step), from the tool list, in (a, b)
  // order: the pair and its block for the implicit products.
  std::vector<ContactPair> tool_springs;
  std::vector<Block> tool_spring_block;
  std::size_t tool_spring_count = 0;
  // Mean of the couplings' reactions over the substeps (symplectic), per tool.
  std::vector<Vec3> wrench_force_sum, wrench_torque_sum;

  // ---- Contact lists (contact_broad.cpp -> contact_narrow.cpp, tool.cpp) ----------------------
  // The live list (lists[live_list]) and the one being built beside it; a build either runs at once
  // when the live list is dirty (a mass moved past the trigger, or the state was restored), or is
  // spread over build_substeps substeps from a snapshot taken when the live list would reach its
  // trigger within build_substeps + 2 substeps, and swapped in when it is done.
  bool list_dirty = true;
  bool bounds_pending = false;                      // the live list's bounds grew since the last check
  double list_trigger2_m2 = 0.0;                    // squared trigger distance
  double list_fill2_m2 = 0.0;                       // the live list's largest half diagonal, squared (or
                                                    // the far bound's, scaled onto the trigger)
  double list_fill_before_m = 0.0;                  // its half diagonal at the substep before
  double list_rate_m = 0.0;                         // its last growth in a substep
  int build_substeps = 1;                           // 1: every build at once
  bool building = false;                            // the other list is being built, spread
  std::array<ContactList, 2> lists;
  int live_list = 0;
  ContactList& live() { return lists[static_cast<std::size_t>(live_list)]; }
  const ContactList& live() const { return lists[static_cast<std::size_t>(live_list)]; }
  ContactList& other() { return lists[static_cast<std::size_t>(1 - live_list)]; }
  std::vector<std::vector<double>> thread_bounds;   // [T][8 n] one mass pass's bounds, merged, reset
  std::uint32_t block_map_mask = 0;
  std::vector<Index> cand_mass;                     // [n] surface masses of a build being started
  std::vector<std::uint64_t> cand_key;              // [n] their cells (edge r) as keys
  std::vector<std::uint32_t> cand_cell;             // [n] their cells in the dense grid
  std::size_t grid_capacity = 0;
  // [T][n + 5] per thread, the sorted x in which the candidate being searched hides its joined
  // neighbours (AVX2 search; slot nc + 4: a spare for the neighbours that are no candidates).
  std::vector<std::vector<double>> hidden_x;
  std::vector<std::vector<Index>> hits;             // [T][n + 4] one candidate's entries within reach
  std::uint32_t bucket_mask = 0;                    // buckets - 1 (a power of two): late candidates, blocks
  int bucket_bits = 0;                              // log2(buckets)
  std::vector<std::vector<std::uint32_t>> stamp;    // [T][n + 1] neighbour marks of a search (n: spare)
  std::vector<std::uint32_t> stamp_epoch;           // [T] the last mark used
  std::size_t list_capacity = 0;                    // pairs of a list (and of each thread's region)

  // ---- Narrow phase -> resolution (contact_narrow.cpp -> contact_resolve.cpp) -----------------
  std::vector<ContactPair> pairs;                   // [list capacity] closer than d_c, sorted
  std::size_t pair_count = 0;
  std::vector<std::uint8_t> in_contact;             // [n] all 0 between phases

  // ---- Implicit solve (integrate_implicit.cpp) ------------------------------------------------
  std::vector<Vec3> force, rhs, dv, r, z, p, ap, w; // [n]
  std::vector<std::array<double, 6>> precond;       // [n] symmetric 3x3: xx, xy, xz, yy, yz, zz
  std::vector<double> diag_mass;                    // [n] mass + h c + h^2 k of a coupling
  struct alignas(64) Partial {
    double s0 = 0, s1 = 0, s2 = 0;
  };
  std::vector<Partial> partial;                     // [mass chunks] per-chunk sums
  // Per (mass chunk, body) segments for the per-body residual sums of the momentum correction.
  struct Segment {
    Index body, begin, end;
  };
  std::vector<Segment> segments;
  std::vector<Index> segment_offset;                // [mass chunks + 1]
  std::vector<Vec3> segment_rsum;
  std::vector<double> segment_msum;
  std::vector<Vec3> body_correction;                // [bodies]
  std::vector<std::uint8_t> body_corrected;         // [bodies]

  // ---- Events and fragments (plasticity.cpp, fragments.cpp) -----------------------------------
  std::vector<Index> broken_events;                 // [ns] springs broken in this step, sorted
  std::size_t broken_event_count = 0;
  std::vector<Index> fragment_root, fragment_size;  // [n]
  std::vector<Index> body_fragments, body_largest_fragment, body_debris;  // [bodies]
  // The update after breaks: marks of its searches (epoch, epoch + 1 for the two sides) and their
  // queues.
  std::vector<std::uint32_t> frag_mark;             // [n]
  std::uint32_t frag_epoch = 0;
  std::vector<Index> frag_queue, frag_queue2;       // [n]
  std::vector<std::uint8_t> body_recount;           // [bodies] a break may have split it: stale

  // ---- Body surfaces (surface.cpp; read by the tool's surface contact and World::surface) -------
  // Derived from spring_connected: which cells are material, which faces are on the surface (0, or
  // 1 / 2: the side whose cell is material, see Model::face_cell), and the surface faces sorted
  // by face id with their masses oriented outward (the first surface_count entries).
  std::vector<std::uint8_t> cell_material;          // [cells]
  std::vector<std::uint8_t> face_surface_side;      // [faces]
  std::vector<SurfaceTriangle> surface_tri;         // [faces]
  std::size_t surface_count = 0;
  // Set when the surface list changes (build_surface, surface_after_breaks): the tool contact's
  // candidates (below) are then gathered anew.
  bool surface_changed = true;
  // The broad phase of the tool's surface contact (contact_tool_surface.cpp, "Broad phase"): per
  // tool, the surface triangles (indices into surface_tri, in the list's order) whose box met the
  // capsule's box grown by the skin when they were gathered, and the capsule's ends then; the
  // surface masses of the bodies a tool touches, and where they were then. The lists hold every
  // triangle the capsule can reach while no capsule end and no such mass has moved
  // kSkinMoveShare of the skin since, and the surface list is unchanged.
  // [tools], [tools x faces], [tools], [2 tools], [n], [n], [n] when a tool has a surface, else
  // empty.
  struct ToolCapsule {
    Vec3 p0 = Vec3::Zero(), p1 = Vec3::Zero();                           // the axis's ends
    Vec3 cen = Vec3::Zero(), vcen = Vec3::Zero(), omega = Vec3::Zero();  // the fitted motion
    double reach = 0.0;                                                  // radius + thickness
    bool ok = false;  // a surface tool with a frame (not crushed onto a line)
  };
  std::vector<ToolCapsule> tool_capsule;  // [tools] this substep's poses
  bool tool_broad_phase = true;  // false: every substep scans the whole list (WorldOptions)
  bool tool_cand_valid = false;
  std::vector<Index> tool_cand;
  std::vector<std::size_t> tool_cand_count;
  std::vector<Vec3> tool_cand_ends;
  std::vector<Index> tool_cand_mass;
  std::vector<Vec3> tool_cand_mass_at;
  std::vector<std::uint8_t> tool_cand_mark;  // a gather's marks, all 0 between gathers
  std::size_t tool_cand_mass_count = 0;
  // The friction of the surface contact (contact_tool_surface.cpp): the surface triangles (indices
  // into surface_tri) one body presses on the tool with in this substep. [faces] when the model
  // has friction anchors, else empty.
  std::vector<Index> friction_touched;
  // Per body, for the tool at hand: its triangles' normal force on the tool, the sums of p w y and
  // of p w over their points (the contact point), and its run in friction_touched. [bodies] with
  // anchors, else empty.
  std::vector<Vec3> friction_normal, friction_moment;
  std::vector<double> friction_weight;
  std::vector<Index> friction_first, friction_count;

  // ---- Output of the step (tool.cpp) -----------------------------------------------------------
  std::vector<ToolWrench> wrench;              // [tools]
};

}  // namespace kudaku::core
