// Basic types shared by the physics core. Eigen only.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

namespace kudaku::core {

using Vec3 = Eigen::Vector3d;
using Quat = Eigen::Quaterniond;
using Mat3 = Eigen::Matrix3d;
using Index = std::uint32_t;

/// Material of a lattice body: the parameters of MODEL.md's spring law, one value for every spring
/// and mass of the body. Lengths are expressed as ratios of the spring's natural length.
struct Material {
  double mass_kg = 1e-4;            ///< mass of each point mass [kg]
  double k1_n_per_m = 45.0;         ///< elastic stiffness before yield [N/m]
  double k2_n_per_m = 0.45;         ///< stiffness after yield [N/m]
  double gamma_ns_per_m = 0.01;     ///< Kelvin-Voigt dashpot [N s/m] (docs/model.md, "Damping")
  double yield_ratio = 1.05;        ///< y_p: l/L at which a spring first yields (> 1)
  double break_ratio = 1.10;        ///< b_p: l/L at which a spring breaks (> y_p)
  /// Coulomb friction of the tool's surface contact against this material (docs/model.md,
  /// "Friction"): static mu_s and dynamic mu_d <= mu_s; 0 and 0 (the default): frictionless.
  double friction_static = 0.0;
  double friction_dynamic = 0.0;
};

}  // namespace kudaku::core
