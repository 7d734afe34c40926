#include "haptics/command_validator.hpp"

#include <cmath>

namespace kudaku::haptics {

const char* verdict_name(Verdict v) {
  switch (v) {
    case Verdict::kAccepted: return "accepted";
    case Verdict::kNormalized: return "normalized";
    case Verdict::kJump: return "jump (re-anchored)";
    case Verdict::kRejectedStale: return "stale seq";
    case Verdict::kRejectedNonFinite: return "non-finite";
    case Verdict::kRejectedQuaternion: return "bad quaternion";
    case Verdict::kRejectedWorkspace: return "outside workspace";
    case Verdict::kRejectedSpeed: return "too fast";
  }
  return "?";
}

std::uint64_t CommandValidator::rejected() const noexcept {
  std::uint64_t n = 0;
  for (int v = 0; v < kVerdictCount; ++v)
    if (!accepted(static_cast<Verdict>(v))) n += counts_[v];
  return n;
}

Verdict CommandValidator::check(std::uint64_t seq, const Vec3& p, const Quat4& q,
                                std::uint64_t tick, Pose& out) noexcept {
  auto verdict = [&](Verdict v) {
    ++counts_[static_cast<int>(v)];
    return v;
  };
  if (seq <= last_seq_) return verdict(Verdict::kRejectedStale);
  for (double x : p)
    if (!std::isfinite(x)) return verdict(Verdict::kRejectedNonFinite);
  for (double x : q)
    if (!std::isfinite(x)) return verdict(Verdict::kRejectedNonFinite);

  // Not finite when a component is ~1e155 or more (its square overflows): rejected too.
  const double qn = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(std::abs(qn - 1.0) <= config_.quaternion_tolerance))
    return verdict(Verdict::kRejectedQuaternion);
  for (int i = 0; i < 3; ++i) {
    if (!(p[i] >= config_.workspace_min_m[i] && p[i] <= config_.workspace_max_m[i]))
      return verdict(Verdict::kRejectedWorkspace);
  }

  Pose next;
  next.position_m = p;
  Verdict v = Verdict::kAccepted;
  if (qn != 1.0) {
    for (int i = 0; i < 4; ++i) next.orientation[i] = q[i] / qn;
    v = Verdict::kNormalized;
  } else {
    next.orientation = q;
  }

  // Speed over the ticks since the last accepted command (at least one tick), for position and
  // orientation alike.
  if (has_reference_) {
    const std::uint64_t ticks = tick > last_tick_ ? tick - last_tick_ : 1;
    const double dt = config_.tick_s * static_cast<double>(ticks);
    const bool too_fast =
        norm(sub(next.position_m, reference_.position_m)) > config_.max_speed_m_per_s * dt ||
        angle_between(reference_.orientation, next.orientation) >
            config_.max_angular_speed_rad_per_s * dt;
    if (too_fast) {
      if (config_.speed_policy == SpeedPolicy::kReject) return verdict(Verdict::kRejectedSpeed);
      v = Verdict::kJump;
    }
  }

  reference_ = next;
  has_reference_ = true;
  last_seq_ = seq;
  last_tick_ = tick;
  out = next;
  return verdict(v);
}

}  // namespace kudaku::haptics
