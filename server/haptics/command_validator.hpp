// Validation of one tool's incoming pose commands: bad numbers never reach the physics.
//
// Checks, in order: a seq not above the last accepted one of this session (stale or replayed),
// non-finite numbers, a zero or non-unit quaternion (normalised when its norm is within
// `quaternion_tolerance` of 1, rejected otherwise), a position outside the workspace box, and a
// jump: a move faster than the maximum tool speed, or a turn faster than the maximum angular
// speed, since the last accepted command. A jump is accepted and reported (the server re-anchors
// the tool, docs/safety.md) or rejected, by policy. Every outcome is counted. Time is measured
// in ticks of the caller's schedule, so the result depends only on what arrived at which tick
// (deterministic), never on the wall clock.
//
// A session is one owner's stream of commands (docs/safety.md, "Ownership"): seq orders the
// commands of one owner only, and begin_session() forgets the last one's seq and pose, so no seq
// value of an earlier writer can lock a tool out.
#pragma once

#include <array>
#include <cstdint>

#include "haptics/types.hpp"

namespace kudaku::haptics {

/// What a jump does: the tool is re-anchored where the device now is (the force restarts from
/// zero and ramps in), or the command is rejected.
enum class SpeedPolicy { kReanchor, kReject };

struct ValidatorConfig {
  double quaternion_tolerance = 1e-3;  ///< |norm - 1| up to this: normalised; above: rejected
  Vec3 workspace_min_m{-1.0, -1.0, -1.0};
  Vec3 workspace_max_m{1.0, 1.0, 1.0};
  double max_speed_m_per_s = 2.0;
  double max_angular_speed_rad_per_s = 20.0;
  SpeedPolicy speed_policy = SpeedPolicy::kReanchor;
  double tick_s = 1e-3;                ///< duration of one tick [s]
};

enum class Verdict : std::uint8_t {
  kAccepted,
  kNormalized,         ///< accepted; the quaternion was renormalised
  kJump,               ///< accepted; faster than the maximum speed: the caller re-anchors
  kRejectedStale,      ///< seq not above the last accepted one of this session
  kRejectedNonFinite,  ///< NaN or Inf in the position or the quaternion
  kRejectedQuaternion, ///< zero or too far from unit norm
  kRejectedWorkspace,  ///< outside the workspace box
  kRejectedSpeed,      ///< a jump, and the policy is kReject
};
inline constexpr int kVerdictCount = 8;

inline bool accepted(Verdict v) {
  return v == Verdict::kAccepted || v == Verdict::kNormalized || v == Verdict::kJump;
}
const char* verdict_name(Verdict v);

struct Pose {
  Vec3 position_m{0, 0, 0};
  Quat4 orientation{1, 0, 0, 0};
};

class CommandValidator {
 public:
  explicit CommandValidator(const ValidatorConfig& config) noexcept : config_(config) {}

  /// Checks a command that arrived for tick `tick`. On acceptance `out` is the device pose to
  /// use (the quaternion normalised) and becomes the reference of the next speed check; on
  /// rejection `out` is untouched.
  Verdict check(std::uint64_t seq, const Vec3& position_m, const Quat4& orientation,
                std::uint64_t tick, Pose& out) noexcept;

  /// A new session (a new owner, or the same writer after its tool was released): the next
  /// command may have any seq >= 1, and its pose is not speed-checked (the tool is re-anchored
  /// to it anyway). The counts stay.
  void begin_session() noexcept {
    last_seq_ = 0;
    has_reference_ = false;
  }

  std::uint64_t last_seq() const noexcept { return last_seq_; }
  std::uint64_t count(Verdict v) const noexcept { return counts_[static_cast<int>(v)]; }
  std::uint64_t rejected() const noexcept;

 private:
  ValidatorConfig config_;
  Pose reference_;
  bool has_reference_ = false;
  std::uint64_t last_seq_ = 0;
  std::uint64_t last_tick_ = 0;
  std::array<std::uint64_t, kVerdictCount> counts_{};
};

}  // namespace kudaku::haptics
