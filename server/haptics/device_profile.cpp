#include "haptics/device_profile.hpp"

namespace kudaku::haptics {

namespace {

DeviceProfile make(const char* name, double force, double torque, double k, double c,
                   double rate, double torque_rate, double speed) {
  DeviceProfile p;
  p.name = name;
  p.max_force_n = force;
  p.max_torque_nm = torque;
  p.coupling_stiffness_n_per_m = k;
  p.coupling_damping_ns_per_m = c;
  p.max_force_rate_n_per_s = rate;
  p.max_torque_rate_nm_per_s = torque_rate;
  p.max_tool_speed_m_per_s = speed;
  return p;
}

}  // namespace

std::optional<DeviceProfile> builtin_profile(std::string_view name) {
  // Peak forces from the vendors' data sheets; stiffness well below each device's rated maximum
  // (Touch ~1 kN/m, Falcon ~2 kN/m, omega ~14 kN/m) so the coupling stays passive at 1 kHz.
  if (name == "touch") return make("touch", 3.3, 0.0, 300, 1.0, 1000, 0, 2.0);
  if (name == "omni") return make("omni", 3.3, 0.0, 300, 1.0, 1000, 0, 2.0);
  if (name == "falcon") return make("falcon", 8.0, 0.0, 600, 2.0, 2000, 0, 2.0);
  if (name == "omega") return make("omega", 12.0, 0.0, 1500, 3.0, 4000, 0, 3.0);
  if (name == "none") return make("none", 0.0, 0.0, 300, 1.0, 0, 0, 2.0);
  return std::nullopt;
}

std::vector<std::string> builtin_profile_names() {
  return {"touch", "omni", "falcon", "omega", "none"};
}

}  // namespace kudaku::haptics
