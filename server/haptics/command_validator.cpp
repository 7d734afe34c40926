#include "haptics/command_validator.hpp"

#include <cmath>

namespace kudaku::haptics {

const char* verdict_name(Verdict v) {
  switch (v) {
    case Verdict::kAccepted: return "accepted";
    case Verdict::kNormalized: return "normalized";
    case Verdict::kLimited: return "speed-limited";
    case Verdict::kRejectedStale: return "stale seq";
    case Verdict::kRejectedNonFinite: return "non-finite";
    case Verdict::kRejectedQuaternion: return "bad quaternion";
    case Verdict::kRejectedWorkspace: return "outside workspace";
    case Verdict::kRejectedSpeed: return "too fast";
  }
  return "?";
}

CommandValidator::CommandValidator(const ValidatorConfig& config, const Pose& initial) noexcept
    : config_(config), last_(initial) {}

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
    if (!accepted(v)) out = last_;
    return v;
  };
  if (seq <= last_seq_) return verdict(Verdict::kRejectedStale);
  for (double x : p)
    if (!std::isfinite(x)) return verdict(Verdict::kRejectedNonFinite);
  for (double x : q)
    if (!std::isfinite(x)) return verdict(Verdict::kRejectedNonFinite);

  const double qn = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(std::abs(qn - 1.0) <= config_.quaternion_tolerance))
    return verdict(Verdict::kRejectedQuaternion);
  for (int i = 0; i < 3; ++i) {
    if (p[i] < config_.workspace_min_m[i] || p[i] > config_.workspace_max_m[i])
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

  // Speed over the ticks since the last accepted command (at least one tick).
  const std::uint64_t ticks = has_tick_ && tick > last_tick_ ? tick - last_tick_ : 1;
  const double max_step = config_.max_speed_m_per_s * config_.tick_s * static_cast<double>(ticks);
  const Vec3 d{p[0] - last_.position_m[0], p[1] - last_.position_m[1], p[2] - last_.position_m[2]};
  const double dist = norm(d);
  if (dist > max_step) {
    if (config_.speed_policy == SpeedPolicy::kReject) return verdict(Verdict::kRejectedSpeed);
    const double s = max_step / dist;
    for (int i = 0; i < 3; ++i) next.position_m[i] = last_.position_m[i] + s * d[i];
    v = Verdict::kLimited;
  }

  last_ = next;
  last_seq_ = seq;
  last_tick_ = tick;
  has_tick_ = true;
  out = next;
  return verdict(v);
}

}  // namespace kudaku::haptics
