#include "tool/motion.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <string>

namespace kudaku::tool {

namespace {

std::string format_str(const char* format, auto... args) {
  char buf[512];
  std::snprintf(buf, sizeof buf, format, args...);
  return buf;
}

std::string str(Vec3 v) { return format_str("(%g, %g, %g)", v.x, v.y, v.z); }

[[noreturn]] void fail(const std::string& what) { throw std::invalid_argument(what); }

void require_finite(Vec3 v, const char* option) {
  if (!client::is_finite(v)) fail(format_str("%s must be finite, got %s", option, str(v).c_str()));
}
void require_positive(double v, const char* option, const char* unit) {
  if (!(v > 0) || !std::isfinite(v)) fail(format_str("%s must be > 0 %s, got %g", option, unit, v));
}
void require_non_negative(double v, const char* option, const char* unit) {
  if (!(v >= 0) || !std::isfinite(v)) fail(format_str("%s must be >= 0 %s, got %g", option, unit, v));
}
Quat checked_orientation(Quat q) {
  if (!client::normalize(q))
    fail(format_str("--orientation must be a non-zero finite quaternion (w x y z), got (%g, %g, %g, %g)",
             q.w, q.x, q.y, q.z));
  return q;
}

// Approach start -> bottom, dwell, retract, pause; `repeat` times without the final pause.
// poke and press are both this, with different defaults and names.
class Plunge final : public Motion {
 public:
  Plunge(const char* name, Vec3 start, Vec3 target, double depth, double speed,
         double retract_speed, double dwell, double pause, int repeat, Quat q)
      : name_(name), start_(start), target_(target), depth_(depth), speed_(speed),
        retract_speed_(retract_speed > 0 ? retract_speed : speed), dwell_(dwell), pause_(pause),
        repeat_(repeat), q_(checked_orientation(q)) {
    require_finite(start, "--start");
    require_finite(target, "--target");
    require_non_negative(depth, "--depth", "m");
    require_positive(speed, "--speed", "m/s");
    if (retract_speed > 0) require_positive(retract_speed, "--retract-speed", "m/s");
    require_non_negative(dwell, name_ == std::string("press") ? "--hold" : "--dwell", "s");
    require_non_negative(pause, "--pause", "s");
    if (repeat < 1) fail(format_str("--repeat must be >= 1, got %d", repeat));
    const double gap = client::norm(target - start);
    if (!(gap > 1e-9))
      fail(format_str("--start and --target must differ (they set the approach direction), both %s",
               str(start).c_str()));
    dir_ = (1.0 / gap) * (target - start);
    bottom_ = target + depth * dir_;
    length_ = gap + depth;
    t_approach_ = length_ / speed_;
    t_retract_ = length_ / retract_speed_;
    cycle_ = t_approach_ + dwell_ + t_retract_ + pause_;
    duration_ = repeat_ * cycle_ - pause_;
  }

  MotionSample at(double t) const override {
    MotionSample s;
    s.orientation = q_;
    if (!(t > 0)) t = 0;
    if (t >= duration_) {
      s.position = start_;
      s.phase = "done";
      s.done = true;
      return s;
    }
    const double u = std::fmod(t, cycle_);
    if (u < t_approach_) {
      s.position = start_ + (speed_ * u) * dir_;
      s.phase = "approach";
    } else if (u < t_approach_ + dwell_) {
      s.position = bottom_;
      s.phase = name_ == std::string("press") ? "hold" : "dwell";
    } else if (u < t_approach_ + dwell_ + t_retract_) {
      const double r = u - t_approach_ - dwell_;
      s.position = bottom_ - (retract_speed_ * r) * dir_;
      s.phase = "retract";
    } else {
      s.position = start_;
      s.phase = "pause";
    }
    return s;
  }

  double duration() const override { return duration_; }
  const char* name() const override { return name_; }
  std::string describe() const override {
    std::string d = format_str("%s: start %s, target %s, depth %g m, speed %g m/s, retract %g m/s", name_,
                        str(start_).c_str(), str(target_).c_str(), depth_, speed_, retract_speed_);
    if (name_ == std::string("press")) return d + format_str(", hold %g s", dwell_);
    return d + format_str(", dwell %g s, pause %g s, %d x", dwell_, pause_, repeat_);
  }

 private:
  const char* name_;
  Vec3 start_, target_;
  double depth_, speed_, retract_speed_, dwell_, pause_;
  int repeat_;
  Quat q_;
  Vec3 dir_{}, bottom_{};
  double length_ = 0, t_approach_ = 0, t_retract_ = 0, cycle_ = 0, duration_ = 0;
};

class Circle final : public Motion {
 public:
  explicit Circle(const CircleParams& p) : p_(p), q_(checked_orientation(p.orientation)) {
    require_finite(p.centre, "--centre");
    require_finite(p.normal, "--normal");
    require_positive(p.radius, "--radius", "m");
    require_positive(p.period, "--period", "s");
    require_non_negative(p.turns, "--turns", "");
    const double nn = client::norm(p.normal);
    if (!(nn > 1e-12)) fail("--normal must be a non-zero vector");
    const Vec3 n = (1.0 / nn) * p.normal;
    // u: the world axis least aligned with n, made perpendicular to it (x for a z normal).
    const Vec3 axis = std::abs(n.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
    const Vec3 up = axis - client::dot(axis, n) * n;
    u_ = (1.0 / client::norm(up)) * up;
    v_ = client::cross(n, u_);
    duration_ = p.turns > 0 ? p.turns * p.period : kForever;
  }

  MotionSample at(double t) const override {
    MotionSample s;
    s.orientation = q_;
    if (!(t > 0)) t = 0;
    s.done = t >= duration_;
    if (s.done) t = duration_;
    const double a = 2.0 * std::numbers::pi * t / p_.period;
    s.position = p_.centre + p_.radius * (std::cos(a) * u_ + std::sin(a) * v_);
    s.phase = s.done ? "done" : "circle";
    return s;
  }
  double duration() const override { return duration_; }
  const char* name() const override { return "circle"; }
  std::string describe() const override {
    return format_str("circle: centre %s, radius %g m, period %g s, normal %s, %s", str(p_.centre).c_str(),
               p_.radius, p_.period, str(p_.normal).c_str(),
               p_.turns > 0 ? format_str("%g turns", p_.turns).c_str() : "endless");
  }

 private:
  CircleParams p_;
  Quat q_;
  Vec3 u_{}, v_{};
  double duration_ = kForever;
};

class Sweep final : public Motion {
 public:
  explicit Sweep(const SweepParams& p) : p_(p), q_(checked_orientation(p.orientation)) {
    require_finite(p.from, "--from");
    require_finite(p.to, "--to");
    require_positive(p.speed, "--speed", "m/s");
    require_non_negative(p.cycles, "--cycles", "");
    length_ = client::norm(p.to - p.from);
    if (!(length_ > 1e-9)) fail("--from and --to must differ, both " + str(p.from));
    dir_ = (1.0 / length_) * (p.to - p.from);
    leg_ = length_ / p.speed;
    duration_ = p.cycles > 0 ? p.cycles * 2.0 * leg_ : kForever;
  }

  MotionSample at(double t) const override {
    MotionSample s;
    s.orientation = q_;
    if (!(t > 0)) t = 0;
    s.done = t >= duration_;
    if (s.done) t = duration_;
    const double u = std::fmod(t, 2.0 * leg_);
    const bool out = u < leg_;
    const double along = out ? p_.speed * u : length_ - p_.speed * (u - leg_);
    s.position = p_.from + std::clamp(along, 0.0, length_) * dir_;
    s.phase = s.done ? "done" : (out ? "forward" : "back");
    return s;
  }
  double duration() const override { return duration_; }
  const char* name() const override { return "sweep"; }
  std::string describe() const override {
    return format_str("sweep: from %s to %s at %g m/s, %s", str(p_.from).c_str(), str(p_.to).c_str(),
               p_.speed, p_.cycles > 0 ? format_str("%g cycles", p_.cycles).c_str() : "endless");
  }

 private:
  SweepParams p_;
  Quat q_;
  double length_ = 0, leg_ = 0, duration_ = kForever;
  Vec3 dir_{};
};

class Hold final : public Motion {
 public:
  explicit Hold(const HoldParams& p) : p_(p), q_(checked_orientation(p.orientation)) {
    require_finite(p.position, "--position");
    if (!(p.duration > 0)) fail(format_str("hold duration must be > 0 s, got %g", p.duration));
  }
  MotionSample at(double t) const override {
    MotionSample s;
    s.position = p_.position;
    s.orientation = q_;
    s.done = t >= p_.duration;
    s.phase = s.done ? "done" : "hold";
    return s;
  }
  double duration() const override { return p_.duration; }
  const char* name() const override { return "hold"; }
  std::string describe() const override {
    return format_str("hold: at %s%s", str(p_.position).c_str(),
               std::isfinite(p_.duration) ? format_str(" for %g s", p_.duration).c_str() : "");
  }

 private:
  HoldParams p_;
  Quat q_;
};

}  // namespace

std::unique_ptr<Motion> make_poke(const PokeParams& p) {
  return std::make_unique<Plunge>("poke", p.start, p.target, p.depth, p.speed, p.retract_speed,
                                  p.dwell, p.pause, p.repeat, p.orientation);
}
std::unique_ptr<Motion> make_press(const PressParams& p) {
  return std::make_unique<Plunge>("press", p.start, p.target, p.depth, p.speed, p.retract_speed,
                                  p.hold, 0.0, 1, p.orientation);
}
std::unique_ptr<Motion> make_circle(const CircleParams& p) { return std::make_unique<Circle>(p); }
std::unique_ptr<Motion> make_sweep(const SweepParams& p) { return std::make_unique<Sweep>(p); }
std::unique_ptr<Motion> make_hold(const HoldParams& p) { return std::make_unique<Hold>(p); }

}  // namespace kudaku::tool
