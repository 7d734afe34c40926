// A closed-loop model of a hand holding a haptic device (docs/haptics.md, "The hand model"): the
// device's handle is a point mass (the device's effective mass plus the part of the hand that
// moves with it), pulled toward where the person means to move it (the scripted reference) by a
// spring-damper, the grip; the force the device renders acts on the same mass.
//
//   m x'' = k_grip (r - x) + b_grip (r' - x') + F
//
// The rendered force F is held for the whole device period (a zero-order hold, as a device's
// amplifier does between two servo cycles); the mass is integrated with semi-implicit Euler in
// substeps of that period. The work F does on the handle over a period is exactly F . (x1 - x0),
// so energy_delivered_j() is the integral of F . v over the device's motion: positive means the
// rendering gave energy to the hand. Plain arithmetic; no allocation, no I/O, no DDS.
#pragma once

#include "kudaku_client/vec.hpp"

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace kudaku::hand {

using client::Vec3;

/// A grip: the hand's impedance on the handle, as seen along any direction.
struct Grip {
  std::string name;
  double stiffness_n_per_m = 0;   ///< k_grip
  double damping_ns_per_m = 0;    ///< b_grip
  double mass_kg = 0;             ///< the hand's share of the moving mass (fingertips, stylus)
};

/// "relaxed" or "stiff" (docs/haptics.md has the values and where they come from); nullopt
/// otherwise.
std::optional<Grip> builtin_grip(std::string_view name);
std::vector<std::string> builtin_grip_names();

/// The effective moving mass at the handle of the device of a server device profile (touch, omni,
/// falcon, omega) [kg]; nullopt for another name (and for "none").
std::optional<double> device_mass_kg(std::string_view profile);

struct HandParams {
  double device_mass_kg = 0.045;
  Grip grip;
  int substeps = 10;  ///< integration substeps per device period, >= 1
};

/// Throws std::invalid_argument for a non-finite or out-of-range parameter (mass <= 0, negative
/// stiffness or damping, substeps < 1 or > 1000), naming it.
void validate(const HandParams& p);

class HandModel {
 public:
  /// The handle at rest at `start` [m]. Throws what validate() throws.
  HandModel(const HandParams& params, const Vec3& start_m);

  /// One device period of `dt_s`: the reference moves in a straight line from where it was to
  /// `reference_m` over the period (velocity (reference_m - previous) / dt_s), the rendered force
  /// `force_n` is held. A non-finite force counts as zero (a device never renders NaN).
  void step(const Vec3& reference_m, const Vec3& force_n, double dt_s);

  const Vec3& position_m() const { return x_; }
  const Vec3& velocity_m_per_s() const { return v_; }
  const Vec3& reference_m() const { return ref_; }
  /// Work of the rendered force on the handle since the start [J] (the integral of F . v dt).
  double energy_delivered_j() const { return energy_j_; }
  /// The same, only the positive part per period: what an observer counts as energy put in.
  double energy_in_j() const { return energy_in_j_; }
  /// Kinetic energy of the moving mass plus the grip spring's stored energy [J].
  double stored_energy_j() const;
  const HandParams& params() const { return p_; }

 private:
  HandParams p_;
  double mass_kg_ = 0;
  Vec3 x_, v_, ref_;
  double energy_j_ = 0, energy_in_j_ = 0;
};

}  // namespace kudaku::hand
