// What a haptic device can render, and how the tool's virtual coupling is tuned for it.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace kudaku::haptics {

struct DeviceProfile {
  std::string name = "touch";
  double max_force_n = 3.3;                 ///< magnitude clamp of the force [N]
  double max_torque_nm = 0.0;               ///< magnitude clamp of the torque [N m]; 0: no torque output
  double coupling_stiffness_n_per_m = 300;  ///< total linear stiffness of the virtual coupling [N/m]
  double coupling_damping_ns_per_m = 1.0;   ///< total linear damping of the coupling [N s/m]
  double max_force_rate_n_per_s = 1000;     ///< largest change of the force magnitude per second [N/s]
  double max_torque_rate_nm_per_s = 10;     ///< the same for torque [N m/s]
  double max_tool_speed_m_per_s = 2.0;      ///< faster commanded motion is a jump (re-anchored or rejected)
  double max_tool_angular_speed_rad_per_s = 20.0;  ///< the same for turning [rad/s]
};

/// The built-in profiles: "touch" and "omni" (3D Systems Touch / Phantom Omni, 3.3 N), "falcon"
/// (Novint Falcon, 8 N), "omega" (Force Dimension omega.x, 12 N), "none" (no force output: a
/// viewer-only tool). Coupling stiffness is kept within what each device renders stably.
std::optional<DeviceProfile> builtin_profile(std::string_view name);

/// Names of builtin_profile(), for help and error messages.
std::vector<std::string> builtin_profile_names();

}  // namespace kudaku::haptics
