// Plain vector types of the haptics layer (no Eigen: the layer sits between DDS arrays and the
// core, and is small enough to do its arithmetic by hand).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

namespace kudaku::haptics {

using Vec3 = std::array<double, 3>;
/// Unit quaternion (w, x, y, z), tool frame -> world frame (docs/protocol.md).
using Quat4 = std::array<double, 4>;

inline double norm(const Vec3& v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

/// ToolFeedback.flags bits; the same values as idl/kudaku.idl's TOOL_FLAG_* (checked where both
/// are visible, in server/app).
enum ToolFlag : std::uint32_t {
  kFlagClamped = 1,
  kFlagWatchdog = 2,
  kFlagRejectedInput = 4,
  kFlagDisengaged = 8,
  kFlagRateLimited = 16,
};

}  // namespace kudaku::haptics
