#include "haptics/output_shaper.hpp"

#include <algorithm>

namespace kudaku::haptics {

namespace {

// Scales v down to length `limit` if it is longer; returns whether it did.
bool clamp_length(Vec3& v, double limit) {
  const double n = norm(v);
  if (n <= limit) return false;
  const double s = n > 0.0 ? limit / n : 0.0;
  for (double& x : v) x *= s;
  return true;
}

// Moves `out` from `prev` toward `target` by at most `max_step`; returns whether it was limited.
bool rate_limit(const Vec3& prev, const Vec3& target, double max_step, Vec3& out) {
  Vec3 d{target[0] - prev[0], target[1] - prev[1], target[2] - prev[2]};
  const bool limited = clamp_length(d, max_step);
  for (int i = 0; i < 3; ++i) out[i] = prev[i] + d[i];
  return limited;
}

}  // namespace

OutputShaper::OutputShaper(const DeviceProfile& profile, const ShaperConfig& config) noexcept
    : profile_(profile), config_(config) {}

void OutputShaper::reset() noexcept {
  last_ = ShapedOutput{};
  watchdog_active_ = false;
}

ShapedOutput OutputShaper::shape(const Vec3& force_n, const Vec3& torque_nm,
                                 const ShapeInput& in) noexcept {
  ShapedOutput out;
  if (!in.output_on) {
    if (in.disengaged) out.flags |= kFlagDisengaged;
    watchdog_active_ = false;
    last_ = out;
    return out;
  }

  Vec3 f = force_n;
  Vec3 t = torque_nm;
  // A non-finite wrench (a physics blow-up) must never reach the device.
  bool finite = true;
  for (int i = 0; i < 3; ++i) finite = finite && std::isfinite(f[i]) && std::isfinite(t[i]);
  if (!finite) {
    f = {0, 0, 0};
    t = {0, 0, 0};
    out.flags |= kFlagClamped;
  }
  // At the clamp counts as clamped: the server's coupling saturates there (tool.max_force), so a
  // press held by the clamp arrives at it, not above it.
  if (clamp_length(f, profile_.max_force_n) ||
      (profile_.max_force_n > 0.0 && norm(f) >= (1.0 - 1e-9) * profile_.max_force_n))
    out.flags |= kFlagClamped;
  if (profile_.max_torque_nm <= 0.0) {
    // A device without torque output (3-DOF: Touch, Omni, Falcon): the torque is dropped; that is
    // what the device is, not a clamp to report every tick.
    t = {0, 0, 0};
  } else if (clamp_length(t, profile_.max_torque_nm)) {
    out.flags |= kFlagClamped;
  }

  double scale = std::clamp(std::isfinite(in.gain) ? in.gain : 0.0, 0.0, 1.0);
  const double age_s = static_cast<double>(in.ticks_since_command) * config_.tick_s;
  if (age_s > config_.watchdog_timeout_s) {
    if (!watchdog_active_) ++watchdog_trips_;
    watchdog_active_ = true;
    const double into = age_s - config_.watchdog_timeout_s;
    scale *= config_.watchdog_ramp_s > 0.0 ? std::max(0.0, 1.0 - into / config_.watchdog_ramp_s)
                                           : 0.0;
    out.flags |= kFlagWatchdog;
  } else {
    watchdog_active_ = false;
  }
  for (int i = 0; i < 3; ++i) {
    f[i] *= scale;
    t[i] *= scale;
  }

  const bool rl_f =
      rate_limit(last_.force_n, f, profile_.max_force_rate_n_per_s * config_.tick_s, out.force_n);
  const bool rl_t = rate_limit(last_.torque_nm, t, profile_.max_torque_rate_nm_per_s * config_.tick_s,
                               out.torque_nm);
  if (rl_f || rl_t) out.flags |= kFlagRateLimited;
  last_ = out;
  return out;
}

}  // namespace kudaku::haptics
