// Scene description: everything a World is built from. Plain parameter structs with their
// defaults in one place; the YAML loader (server/config) fills them and validates every field.
#pragma once

#include <cmath>
#include <limits>
#include <string>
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
  /// A drive holds part of the body (its handle) at a constant velocity, as a hand would: the
  /// paper's patterns move one body "at a constant speed" into another. The handle is the
  /// `drive_handle_fraction` of the masses farthest back along the drive velocity (lowest along
  /// +z when the velocity is zero). 0 means no drive. Handle masses are kinematic: they ignore
  /// forces, the floor, and act as infinitely heavy in contacts.
  double drive_handle_fraction = 0.0;
  Vec3 drive_velocity_m_per_s = Vec3::Zero();
  /// How long the drive holds the handle [s]; then the whole body is free. Infinite: for good.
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
  /// Capacity of the candidate-pair array, per mass; pairs past it are dropped and counted.
  int max_pairs_per_mass = 8;
  /// Contacts of a haptic tool's masses are unilateral springs solved implicitly with the body
  /// (docs/model.md, "Tools"), so the device feels a force that grows smoothly with depth.
  /// Rest length of those springs as a ratio of the smallest lattice spacing. 1.0 keeps a tool's
  /// masses out of the voids of a body's lattice (a void's masses are 0.61 L to 0.71 L away,
  /// beyond d_c), where they would sit without any force.
  double tool_distance_ratio = 1.0;
  double tool_stiffness_n_per_m = 500.0;
  double tool_damping_ns_per_m = 0.05;
};

struct SolverDesc {
  int max_iterations = 40;          ///< CG iteration cap: bounds the cost of a step
  double tolerance = 1e-4;          ///< relative residual at which CG stops early (docs/model.md)
};

/// Thresholds of the outcome classifier (docs/model.md, "Outcome classes").
struct ClassifierDesc {
  double smash_max_largest_share = 0.5;     ///< largest fragment below this share: smash
  double disunion_max_largest_share = 0.95; ///< below this (and not smash): disunion
  double crush_min_yielded = 0.5;           ///< yielded fraction at least this ...
  double crush_max_broken = 0.05;           ///< ... and broken fraction at most this: crush
  double stability_max_yielded = 0.01;      ///< yielded fraction above this, or any break: crack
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
};

/// The paper's common material (MODEL.md, "Experiments to reproduce"), with the shipped damping.
inline Material paper_material() { return Material{}; }

}  // namespace kudaku::core
