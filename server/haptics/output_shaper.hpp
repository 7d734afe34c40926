// What the device is told to render, from the coupling's raw wrench: the safety contract of
// docs/safety.md for one tool.
//
// Per tick, in this order:
//  1. off (no owner, dead-man switch released, the server stopping): zero at once, no ramp
//     (DISENGAGED when it is the switch);
//  2. clamp: a force (torque) longer than the profile's maximum is scaled down along its own
//     direction (CLAMPED); a non-finite wrench becomes zero (CLAMPED);
//  3. watchdog: when no valid command arrived for longer than the timeout, the output is scaled
//     by a factor that falls linearly from 1 to 0 over the ramp time and stays 0 until a valid
//     command arrives (WATCHDOG); each trip is counted once;
//  4. gain: the session's engage gain in [0, 1] (ToolSession: 0 after a transition, ramping in);
//  5. rate limit: the change from the previous tick's output is at most rate * dt (RATE_LIMITED).
// Because the clamp ball is convex, the gains are in [0, 1] and the previous output was inside
// it, the rate-limited output stays inside the clamp too. Plain arithmetic: no allocation, no
// exceptions.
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

/// The tool's situation this tick, from its session.
struct ShapeInput {
  bool output_on = false;   ///< owned and engaged
  bool disengaged = false;  ///< off because the owner's dead-man switch is released
  std::uint64_t ticks_since_command = 0;  ///< 0: a valid command was taken this tick
  double gain = 1.0;        ///< engage gain in [0, 1]
};

class OutputShaper {
 public:
  OutputShaper(const DeviceProfile& profile, const ShaperConfig& config) noexcept;

  /// One tick.
  ShapedOutput shape(const Vec3& force_n, const Vec3& torque_nm, const ShapeInput& in) noexcept;

  /// Back to zero output and no watchdog.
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
