// The stdin pose format of `kudaku-tool --motion stdin`: one pose per line,
//
//   x y z [qw qx qy qz] [engaged]        position [m], world frame (z up); unit quaternion
//                                        (w, x, y, z) tool -> world; engaged 1/0, true/false,
//                                        on/off, yes/no
//
// separated by whitespace and/or single commas; `#` starts a comment; blank lines are skipped.
// So 3, 4, 7 or 8 fields. A quaternion is normalized (a driver's rounding is fine); a zero or
// non-finite one is refused, as are non-finite coordinates. Pure parsing, no I/O: unit-tested.
#pragma once

#include "kudaku_client/vec.hpp"

#include <string>
#include <string_view>

namespace kudaku::tool {

struct StdinPose {
  client::Vec3 position;
  client::Quat orientation;   // meaningful when has_orientation
  bool engaged = true;        // meaningful when has_engaged
  bool has_orientation = false;
  bool has_engaged = false;
};

struct ParsedLine {
  enum class Kind { kEmpty, kPose, kError };
  Kind kind = Kind::kEmpty;
  StdinPose pose;
  /// kError: what is wrong, without the line number (e.g. "field 2 (y): 'abc' is not a number").
  std::string error;
  /// The quaternion's norm differed from 1 by more than 1e-6 and was normalized.
  bool renormalized = false;
};

ParsedLine parse_pose_line(std::string_view line);

/// "stdin:<line_number>: <error>", the form kudaku-tool reports a bad line in.
std::string format_line_error(std::size_t line_number, const std::string& error);

}  // namespace kudaku::tool
