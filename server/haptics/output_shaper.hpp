// What the device is told to render, from the coupling's raw wrench: the safety contract of
// ARCHITECTURE.md, "Safety contract with the device", for one tool.
//
// Per tick, in this order:
//  1. disengaged (dead-man switch released): zero at once, no ramp (DISENGAGED);
//  2. clamp: a force (torque) longer than the profile's maximum is scaled down along its own
//     direction (CLAMPED);
//  3. watchdog: when no valid command arrived for longer than the timeout, the output is scaled
//     by a factor that falls linearly from 1 to 0 over the ramp time and stays 0 until a valid
//     command arrives (WATCHDOG); each trip is counted once;
//  4. rate limit: the change from the previous tick's output is at most rate * dt (RATE_LIMITED).
// Because the clamp ball is convex and the previous output was inside it, the rate-limited
// output stays inside the clamp too. Plain arithmetic: no allocation, no exceptions.
#pragma once

#include <cstdint>

#include "haptics/device_profile.hpp"
#include "haptics/types.hpp"

namespace kudaku::haptics {

struct ShaperConfig {
  double tick_s = 1e-3;               ///< [s]
  double watchdog_timeout_s = 0.010;  ///< no valid command for longer than this: ramp down [s]
  double watchdog_ramp_s = 0.010;     ///< time from full output to zero [s]; 0: cut at once
};

struct ShapedOutput {
  Vec3 force_n{0, 0, 0};
  Vec3 torque_nm{0, 0, 0};
  std::uint32_t flags = 0;  ///< ToolFlag bits
};

class OutputShaper {
 public:
  OutputShaper(const DeviceProfile& profile, const ShaperConfig& config) noexcept;

  /// One tick. `ticks_since_command`: ticks since the last valid command was taken (0: this
  /// tick's). `engaged`: the last valid command's dead-man switch.
  ShapedOutput shape(const Vec3& force_n, const Vec3& torque_nm, bool engaged,
                     std::uint64_t ticks_since_command) noexcept;

  /// Back to zero output and no watchdog (scene reload).
  void reset() noexcept;

  std::uint64_t watchdog_trips() const noexcept { return watchdog_trips_; }
  bool watchdog_active() const noexcept { return watchdog_active_; }
  const ShapedOutput& last() const noexcept { return last_; }

 private:
  DeviceProfile profile_;
  ShaperConfig config_;
  ShapedOutput last_;
  bool watchdog_active_ = false;
  std::uint64_t watchdog_trips_ = 0;
};

}  // namespace kudaku::haptics
