// Plain vector types of the haptics layer (no Eigen: the layer sits between DDS arrays and the
// core, and is small enough to do its arithmetic by hand). server/app/convert.hpp is the one
// place that converts these to and from Eigen and the IDL arrays.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

namespace kudaku::haptics {

using Vec3 = std::array<double, 3>;
/// Unit quaternion (w, x, y, z), tool frame -> world frame (docs/protocol.md).
using Quat4 = std::array<double, 4>;

inline constexpr Quat4 kIdentityQuat{1, 0, 0, 0};

inline double norm(const Vec3& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }
inline Vec3 add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
inline Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3 scale(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }

/// Hamilton product a * b (apply b, then a).
inline Quat4 mul(const Quat4& a, const Quat4& b) {
  return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
          a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
          a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}
inline Quat4 conj(const Quat4& q) { return {q[0], -q[1], -q[2], -q[3]}; }

/// Rotation angle of a unit quaternion [rad], in [0, pi] (q and -q are the same rotation).
inline double angle(const Quat4& q) {
  const double v = std::sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  return 2.0 * std::atan2(v, std::abs(q[0]));
}

/// Angle of the rotation that takes a to b [rad], in [0, pi].
inline double angle_between(const Quat4& a, const Quat4& b) { return angle(mul(b, conj(a))); }

/// The unit quaternion q with its rotation angle scaled by `s` in [0, 1] about the same axis
/// (s = 0: identity; s = 1: q). Takes the short way round (w >= 0).
inline Quat4 scale_rotation(const Quat4& q, double s) {
  const double sign = q[0] < 0 ? -1.0 : 1.0;
  const double v = std::sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (v < 1e-15) return kIdentityQuat;
  const double half = std::atan2(v, sign * q[0]) * s;
  const double k = std::sin(half) / v * sign;
  return {std::cos(half), q[1] * k, q[2] * k, q[3] * k};
}

/// ToolFeedback.flags bits; the same values as idl/kudaku.idl's TOOL_FLAG_* (checked where both
/// are visible, in server/app).
enum ToolFlag : std::uint32_t {
  kFlagClamped = 1,
  kFlagWatchdog = 2,
  kFlagRejectedInput = 4,
  kFlagDisengaged = 8,
  kFlagRateLimited = 16,
  kFlagEngaging = 32,
  kFlagHold = 64,
  kFlagUnowned = 128,
  kFlagForeignInput = 256,
};

}  // namespace kudaku::haptics
