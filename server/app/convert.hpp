// The one place that converts vectors and quaternions between the three forms the server
// handles: Eigen (server/core), the haptics layer's arrays (server/haptics/types.hpp) and the
// IDL's plain double arrays (idl/kudaku.idl: position[3], orientation[4] as w, x, y, z).
#pragma once

#include "core/types.hpp"
#include "haptics/command_validator.hpp"
#include "haptics/types.hpp"

namespace kudaku::server {

inline haptics::Vec3 to_haptics(const core::Vec3& v) { return {v.x(), v.y(), v.z()}; }
inline haptics::Quat4 to_haptics(const core::Quat& q) { return {q.w(), q.x(), q.y(), q.z()}; }
inline haptics::Pose to_haptics(const core::Vec3& p, const core::Quat& q) {
  return {to_haptics(p), to_haptics(q)};
}

inline core::Vec3 to_core(const haptics::Vec3& v) { return {v[0], v[1], v[2]}; }
inline core::Quat to_core(const haptics::Quat4& q) { return {q[0], q[1], q[2], q[3]}; }

inline haptics::Vec3 from_idl3(const double (&v)[3]) { return {v[0], v[1], v[2]}; }
inline haptics::Quat4 from_idl4(const double (&q)[4]) { return {q[0], q[1], q[2], q[3]}; }

inline void to_idl(const haptics::Vec3& v, double (&out)[3]) {
  for (int i = 0; i < 3; ++i) out[i] = v[static_cast<std::size_t>(i)];
}
inline void to_idl(const haptics::Quat4& q, double (&out)[4]) {
  for (int i = 0; i < 4; ++i) out[i] = q[static_cast<std::size_t>(i)];
}
inline void to_idl(const core::Vec3& v, double (&out)[3]) { to_idl(to_haptics(v), out); }
inline void to_idl(const core::Quat& q, double (&out)[4]) { to_idl(to_haptics(q), out); }

}  // namespace kudaku::server
