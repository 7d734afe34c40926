// Validation of one tool's incoming pose commands: bad numbers never reach the physics.
//
// Checks, in order: a seq not above the last accepted one (stale or replayed), non-finite numbers,
// a zero or non-unit quaternion (normalised when its norm is within `quaternion_tolerance` of 1,
// rejected otherwise), a position outside the workspace box, and a jump faster than the maximum
// tool speed (limited to that speed along the jump, or rejected, by policy). Every outcome is
// counted. Time is measured in ticks of the caller's schedule, so the result depends only on what
// arrived at which tick (deterministic), never on the wall clock.
#pragma once

#include <array>
#include <cstdint>

#include "haptics/types.hpp"

namespace kudaku::haptics {

enum class SpeedPolicy { kLimit, kReject };

struct ValidatorConfig {
  double quaternion_tolerance = 1e-3;  ///< |norm - 1| up to this: normalised; above: rejected
  Vec3 workspace_min_m{-1.0, -1.0, -1.0};
  Vec3 workspace_max_m{1.0, 1.0, 1.0};
  double max_speed_m_per_s = 2.0;
  SpeedPolicy speed_policy = SpeedPolicy::kLimit;
  double tick_s = 1e-3;                ///< duration of one tick [s]
};

enum class Verdict : std::uint8_t {
  kAccepted,
  kNormalized,         ///< accepted; the quaternion was renormalised
  kLimited,            ///< accepted; the jump was shortened to the maximum speed
  kRejectedStale,      ///< seq not above the last accepted one
  kRejectedNonFinite,  ///< NaN or Inf in the position or the quaternion
  kRejectedQuaternion, ///< zero or too far from unit norm
  kRejectedWorkspace,  ///< outside the workspace box
  kRejectedSpeed,      ///< too fast, and the policy is kReject
};
inline constexpr int kVerdictCount = 8;

inline bool accepted(Verdict v) {
  return v == Verdict::kAccepted || v == Verdict::kNormalized || v == Verdict::kLimited;
}
const char* verdict_name(Verdict v);

struct Pose {
  Vec3 position_m{0, 0, 0};
  Quat4 orientation{1, 0, 0, 0};
};

class CommandValidator {
 public:
  /// `initial` is where the tool is before any command (its scene pose): the first command's
  /// speed is measured from there.
  CommandValidator(const ValidatorConfig& config, const Pose& initial) noexcept;

  /// Checks a command that arrived for tick `tick`. On acceptance `out` is the pose to apply and
  /// becomes the reference for the next check; on rejection `out` is the last accepted pose.
  Verdict check(std::uint64_t seq, const Vec3& position_m, const Quat4& orientation,
                std::uint64_t tick, Pose& out) noexcept;

  /// Forget the seq history (a client restarted after its tool went silent); the pose stays.
  void reset_seq() noexcept { last_seq_ = 0; }

  const Pose& last_pose() const noexcept { return last_; }
  std::uint64_t last_seq() const noexcept { return last_seq_; }
  std::uint64_t count(Verdict v) const noexcept { return counts_[static_cast<int>(v)]; }
  std::uint64_t rejected() const noexcept;

 private:
  ValidatorConfig config_;
  Pose last_;
  std::uint64_t last_seq_ = 0;
  std::uint64_t last_tick_ = 0;
  bool has_tick_ = false;
  std::array<std::uint64_t, kVerdictCount> counts_{};
};

}  // namespace kudaku::haptics
