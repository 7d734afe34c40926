#include "hand/hand_model.hpp"

#include <cmath>
#include <stdexcept>

namespace kudaku::hand {

std::optional<Grip> builtin_grip(std::string_view name) {
  // Orders of magnitude of the hand's impedance on a held stylus or fingertip, from
  // identification studies (Hajian and Howe 1997, fingertip: 50..400 N/m, 1.5..4 N s/m,
  // 4..14 g rising with the grip force; Kuchenbecker, Park and Niemeyer 2003, a wrist holding a
  // stylus: stiffness and damping several times higher when the grip is tightened). "relaxed" is
  // a light fingertip grasp, "stiff" a tight grip with the arm braced.
  if (name == "relaxed") return Grip{"relaxed", 100.0, 1.5, 0.010};
  if (name == "stiff") return Grip{"stiff", 800.0, 5.0, 0.050};
  return std::nullopt;
}

std::vector<std::string> builtin_grip_names() { return {"relaxed", "stiff"}; }

std::optional<double> device_mass_kg(std::string_view profile) {
  // Apparent mass at the handle near the workspace centre, as vendors and device studies give it
  // (Touch / Phantom Omni about 45 g; Falcon about 150 g; omega.3 about 170 g).
  if (profile == "touch" || profile == "omni") return 0.045;
  if (profile == "falcon") return 0.150;
  if (profile == "omega") return 0.170;
  return std::nullopt;
}

void validate(const HandParams& p) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("hand model: " + what); };
  if (!(std::isfinite(p.device_mass_kg) && p.device_mass_kg > 0 && p.device_mass_kg <= 100))
    bad("device mass " + std::to_string(p.device_mass_kg) + " kg: allowed (0, 100]");
  if (!(std::isfinite(p.grip.mass_kg) && p.grip.mass_kg >= 0 && p.grip.mass_kg <= 100))
    bad("grip mass " + std::to_string(p.grip.mass_kg) + " kg: allowed [0, 100]");
  if (!(std::isfinite(p.grip.stiffness_n_per_m) && p.grip.stiffness_n_per_m >= 0 &&
        p.grip.stiffness_n_per_m <= 1e6))
    bad("grip stiffness " + std::to_string(p.grip.stiffness_n_per_m) + " N/m: allowed [0, 1e6]");
  if (!(std::isfinite(p.grip.damping_ns_per_m) && p.grip.damping_ns_per_m >= 0 &&
        p.grip.damping_ns_per_m <= 1e4))
    bad("grip damping " + std::to_string(p.grip.damping_ns_per_m) + " N s/m: allowed [0, 1e4]");
  if (p.substeps < 1 || p.substeps > 1000)
    bad("substeps " + std::to_string(p.substeps) + ": allowed [1, 1000]");
}

HandModel::HandModel(const HandParams& params, const Vec3& start_m)
    : p_(params), x_(start_m), ref_(start_m) {
  validate(p_);
  mass_kg_ = p_.device_mass_kg + p_.grip.mass_kg;
}

void HandModel::step(const Vec3& reference_m, const Vec3& force_n, double dt_s) {
  if (!(dt_s > 0) || !std::isfinite(dt_s)) return;
  const Vec3 f = client::is_finite(force_n) ? force_n : Vec3{};
  const Vec3 r0 = ref_;
  const Vec3 r1 = client::is_finite(reference_m) ? reference_m : ref_;
  const Vec3 rv = (1.0 / dt_s) * (r1 - r0);
  const double h = dt_s / p_.substeps;
  const double k = p_.grip.stiffness_n_per_m, b = p_.grip.damping_ns_per_m;
  const Vec3 x0 = x_;
  for (int s = 0; s < p_.substeps; ++s) {
    const double phi = static_cast<double>(s + 1) / p_.substeps;
    const Vec3 r = r0 + phi * (r1 - r0);
    // Semi-implicit in the grip's damping (stable for any b): v1 = (m v0 + h (k (r - x) + b r' + F)) / (m + h b).
    const Vec3 drive = k * (r - x_) + b * rv + f;
    v_ = (1.0 / (mass_kg_ + h * b)) * (mass_kg_ * v_ + h * drive);
    x_ = x_ + h * v_;
  }
  ref_ = r1;
  const double w = client::dot(f, x_ - x0);
  energy_j_ += w;
  if (w > 0) energy_in_j_ += w;
}

double HandModel::stored_energy_j() const {
  const Vec3 d = ref_ - x_;
  return 0.5 * mass_kg_ * client::dot(v_, v_) + 0.5 * p_.grip.stiffness_n_per_m * client::dot(d, d);
}

}  // namespace kudaku::hand
