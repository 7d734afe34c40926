// Scripted tool motions: pure functions of time (no clock, no DDS), so they are unit-tested on
// their own and the client only samples them. Positions in kudaku's world frame [m], z up.
#pragma once

#include "kudaku_client/vec.hpp"

#include <limits>
#include <memory>
#include <string>

namespace kudaku::tool {

using client::Quat;
using client::Vec3;

inline constexpr double kForever = std::numeric_limits<double>::infinity();

/// One sample of a motion: where the tool should be at time t.
struct MotionSample {
  Vec3 position;   // [m] world
  Quat orientation;
  /// Phase name for the status line ("approach", "dwell", "retract", "pause", ...).
  const char* phase = "";
  /// t is at or past the motion's end (the pose is then its final pose).
  bool done = false;
};

/// A motion: pose as a function of time since the motion started [s]. Implementations are
/// immutable after construction, so at() is safe from any thread and at any t (t < 0 is t = 0).
class Motion {
 public:
  virtual ~Motion() = default;
  virtual MotionSample at(double t) const = 0;
  /// Total duration [s]; kForever for an endless motion (circle, sweep, hold by default).
  virtual double duration() const = 0;
  /// One line describing the motion and its parameters, for logs and the summary.
  virtual std::string describe() const = 0;
  virtual const char* name() const = 0;
};

/// poke: from `start`, move along the unit direction d = (target - start) / |target - start| at
/// `speed` to `depth` past `target` (the bottom, target + depth d), stay there `dwell`, move back
/// to `start` at `retract_speed`, wait `pause`; `repeat` times (no pause after the last retract).
struct PokeParams {
  Vec3 start{0, 0, 0.05};
  Vec3 target{0, 0, 0};
  double depth = 0.005;          // [m] past the target, >= 0
  double speed = 0.02;           // [m/s] approach, > 0
  double retract_speed = 0;      // [m/s] retract; <= 0 means the approach speed
  double dwell = 0;              // [s] at the bottom, >= 0
  double pause = 0.25;           // [s] at the start between pokes, >= 0
  int repeat = 3;                // pokes, >= 1
  Quat orientation{};
};

/// press: approach like poke, hold at `depth` for `hold`, retract once.
struct PressParams {
  Vec3 start{0, 0, 0.05};
  Vec3 target{0, 0, 0};
  double depth = 0.005;          // [m]
  double speed = 0.01;           // [m/s]
  double retract_speed = 0;      // [m/s]; <= 0: the approach speed
  double hold = 2.0;             // [s] at depth
  Quat orientation{};
};

/// circle: centre + radius (cos(w t) u + sin(w t) v), w = 2 pi / period, with u, v an orthonormal
/// basis of the plane normal to `normal` (normal z: u = x, v = y, counter-clockwise seen from
/// above); `turns` revolutions, 0 = endless. Starts at centre + radius u.
struct CircleParams {
  Vec3 centre{0, 0, 0.02};
  double radius = 0.02;          // [m], > 0
  double period = 2.0;           // [s] per revolution, > 0
  Vec3 normal{0, 0, 1};          // non-zero
  double turns = 0;              // >= 0; 0: endless
  Quat orientation{};
};

/// sweep: from `from` to `to` and back at constant `speed` (a triangle wave); `cycles` round
/// trips, 0 = endless.
struct SweepParams {
  Vec3 from{-0.03, 0, 0.01};
  Vec3 to{0.03, 0, 0.01};
  double speed = 0.02;           // [m/s], > 0
  double cycles = 0;             // >= 0; 0: endless
  Quat orientation{};
};

/// hold: stay at `position`; `duration` [s], kForever = until stopped.
struct HoldParams {
  Vec3 position{0, 0, 0.05};
  double duration = kForever;
  Quat orientation{};
};

/// Factories validate the parameters and throw std::invalid_argument with a message that names
/// the offending option (e.g. "--speed must be > 0 m/s, got 0"). The orientation is normalized;
/// a zero or non-finite one is refused.
std::unique_ptr<Motion> make_poke(const PokeParams& p);
std::unique_ptr<Motion> make_press(const PressParams& p);
std::unique_ptr<Motion> make_circle(const CircleParams& p);
std::unique_ptr<Motion> make_sweep(const SweepParams& p);
std::unique_ptr<Motion> make_hold(const HoldParams& p);

}  // namespace kudaku::tool
