// Scene description: everything a World is built from. Plain parameter structs with their
// defaults in one place; the YAML loader (server/config) fills them and validates every field.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "core/shape.hpp"
#include "core/types.hpp"

namespace kudaku::core {

/// A body held by a haptic device: its handle is coupled to the commanded pose by a virtual
/// coupling, a spring-damper from each handle mass to where the pose puts it. Together the springs
/// are a linear spring-damper of the given totals and an angular one that follows from the
/// handle's shape (docs/model.md, "Tools"). The force and torque the device renders are the
/// coupling's reaction. Tools point along -z of their body frame; the handle is the given
/// fraction of the masses highest along +z of the body frame.
struct ToolCouplingDesc {
  bool enabled = false;
  double handle_fraction = 0.3;
  double stiffness_n_per_m = 300.0;   ///< total linear stiffness of the coupling [N/m]
  double damping_ns_per_m = 1.0;      ///< total linear damping of the coupling [N s/m]
  /// Largest force the coupling exerts on the tool [N]; 0: no limit. The server sets it to the
  /// device's force clamp, so the tool never pushes harder than the device renders.
  double max_force_n = 0.0;
};

struct BodyDesc {
  std::string name;
  std::string material_name;        ///< for reports only
  Material material;
  double spacing_m = 0.01;          ///< lattice spacing L = natural spring length [m]
  Shape shape = Shape::sphere(0.04);
  Vec3 position_m = Vec3::Zero();   ///< world position of the body origin (a lattice mass)
  Quat orientation = Quat::Identity();
  Vec3 velocity_m_per_s = Vec3::Zero();
  Vec3 angular_velocity_rad_per_s = Vec3::Zero();  ///< about the body origin
  /// A drive moves the body at a constant velocity (docs/model.md, "Drives"), in one of two ways:
  /// - handle (drive_handle_fraction > 0): the `drive_handle_fraction` of the masses farthest back
  ///   along the drive velocity (lowest along +z when it is zero) are held at that velocity, as a
  ///   hand would hold them. They are kinematic: they ignore forces and the floor, and act as
  ///   infinitely heavy in contacts.
  /// - centre of mass (drive_center_of_mass): every substep the same velocity change is added to
  ///   every mass of the body so that its centre of mass moves at that velocity; no mass is held,
  ///   so the body deforms, breaks and smashes freely while it is pushed on at a constant speed.
  /// Neither (the default): the body only has its initial velocity.
  double drive_handle_fraction = 0.0;
  bool drive_center_of_mass = false;
  Vec3 drive_velocity_m_per_s = Vec3::Zero();
  /// How long the drive acts [s]; then the whole body is free. Infinite: for good.
  double drive_duration_s = std::numeric_limits<double>::infinity();
  ToolCouplingDesc tool;
};

struct FloorDesc {
  bool enabled = true;
  double height_m = 0.0;            ///< the plane z = height; masses are points on it
};

struct ContactDesc {
  bool enabled = true;
  /// d_c as a ratio of the smallest lattice spacing in the scene; sqrt(3)/3 is the distance from a
  /// tetrahedron face's centroid to its vertices, so a mass cannot slip through a face.
  double distance_ratio = std::sqrt(3.0) / 3.0;
  /// Capacity of the contact list (pairs within contact distance plus skin), per mass of the scene;
  /// pairs past it are dropped and counted (StepProfile::contact_overflow), the same ones for any
  /// thread count.
  int max_pairs_per_mass = 8;
  /// Contacts of a haptic tool's masses are unilateral springs solved implicitly with the body
  /// (docs/model.md, "Tools"), so the device feels a force that grows smoothly with depth.
  /// Rest length of those springs as a ratio of the smallest lattice spacing. 1.0 keeps a tool's
  /// masses out of the voids of a body's lattice (a void's masses are 0.61 L to 0.71 L away,
  /// beyond d_c), where they would sit without any force.
  double tool_distance_ratio = 1.0;
  double tool_stiffness_n_per_m = 500.0;
  double tool_damping_ns_per_m = 0.05;
  /// A tool carved from a capsule or a sphere touches bodies with that shape against their surface
  /// triangles (docs/model.md, "Tool contact against surfaces"); false: with the mass contact
  /// springs above. Symplectic Euler only (implicit Euler keeps the springs).
  bool tool_surface = true;
  /// The surface contact's thickness as a ratio of the smallest lattice spacing: a body's surface
  /// is felt within this distance of the tool's capsule. 0.45 puts the shipped tools' first touch
  /// where their mass contact springs had it (their masses reach 1 L; the carved capsule's tip
  /// lies 0.55 L below the lowest mass), so scenes and scripts keep their heights.
  double tool_thickness_ratio = 0.45;
  /// The contact list's skin as a ratio of the smallest lattice spacing: the list holds every
  /// candidate pair within its contact distance plus the skin, and is rebuilt only when a mass
  /// moved more than half the skin or a spring broke (docs/model.md, "Contact"). It changes the
  /// cost of a step, never its result.
  double skin_ratio = 0.75;
  /// The substeps a contact list build is spread over (docs/model.md, "Contact"): with 1 a build
  /// runs at once when the list must be rebuilt; with S > 1 the next list is built beside the live
  /// one from a snapshot taken when the live list has used half its trigger, its first substep
  /// sorting the candidates and the S - 1 after it each searching a share of them. Cost only,
  /// never the result.
  int build_substeps = 4;
};

/// How the world advances by one tick (docs/model.md, "One step").
enum class Integrator : std::uint8_t {
  kSymplectic = 0,  ///< symplectic (semi-implicit) Euler with N substeps per tick
  kImplicit = 1,    ///< linearized implicit Euler over the whole tick, block-Jacobi CG
};

struct SolverDesc {
  Integrator integrator = Integrator::kSymplectic;
  /// Symplectic: substeps per tick; 0 derives them from the stability bound and the safety share
  /// (docs/model.md, "Stability bound"). A fixed count below the stability limit is refused.
  int substeps = 0;
  /// Symplectic: the share of the stability limit a substep may use, s in h w <= 2 s (with the
  /// damping term, (h w)^2 + 2 h beta <= 4 s^2). Set by the accuracy study (docs/model.md).
  double substep_safety = 0.9;
  /// Symplectic: a scene whose bound needs more substeps than this is refused (bounds the cost).
  int max_substeps = 64;
  /// Symplectic, tests only (not a scene key): run a fixed `substeps` even below the bound.
  bool allow_unstable = false;
  int max_iterations = 40;          ///< implicit: CG iteration cap, bounds the cost of a step
  double tolerance = 1e-4;          ///< implicit: relative residual at which CG stops early
};

std::string_view integrator_name(Integrator i);

/// Thresholds of the outcome classifier (docs/model.md, "Outcome classes"), each read from the
/// paper's description of its class (its 3.1), not fitted to any map.
struct ClassifierDesc {
  /// smash, "fragmented into many small pieces": no piece holds half of the masses.
  double smash_max_largest_share = 0.5;
  /// disunion, "a large fragment and several small pieces": pieces other than the largest hold at
  /// least a twentieth of the masses (otherwise the body counts as one piece, maybe with debris).
  double disunion_max_largest_share = 0.95;
  /// crush, "the shape collapsed": the piece's shape changed by a tenth of the body's size (RMS
  /// distance from the initial positions after the best rigid motion, over the initial radius of
  /// gyration; a sphere flattened by about 12 %). Below it the shape counts as kept (crack, dent).
  double crush_min_shape_change = 0.1;
  /// stability, "no spring left the elastic range": the share of yielded springs allowed.
  double stability_max_yielded = 0.0;
};

/// A mesh file a body's shape is carved from, as the loader read it (for reports and recordings:
/// the server pins `hash` with an override so a re-simulation reads the same file).
struct MeshSourceDesc {
  std::string key;            ///< the shape's key, e.g. "bodies[0].shape.union[1].mesh"
  std::string hash_override;  ///< the --set path of its hash key, e.g. "bodies.0.shape.mesh.hash"
  std::string file;           ///< as written in the scene
  std::string path;           ///< as opened
  std::string hash;           ///< XXH3-128 of the file's bytes, 32 hex digits
  std::size_t triangles = 0;  ///< after welding
  std::size_t masses = 0;     ///< lattice sites inside, in the mesh's own frame
  std::string notes;          ///< what the loader fixed or accepted, "" if nothing
};

struct SceneDesc {
  std::string name = "scene";
  double dt_s = 1e-3;
  double duration_s = 2.0;          ///< default run length of the offline runner [s]
  Vec3 gravity_m_per_s2 = Vec3::Zero();
  FloorDesc floor;
  ContactDesc contact;
  SolverDesc solver;
  ClassifierDesc classifier;
  std::vector<BodyDesc> bodies;
  std::vector<MeshSourceDesc> meshes;  ///< every mesh shape of the bodies, in document order
};

/// The paper's common material (MODEL.md, "Experiments to reproduce"), with the shipped damping.
inline Material paper_material() { return Material{}; }

}  // namespace kudaku::core
