#include "haptic_study/study.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <sstream>
#include <stdexcept>

#include "chart/chart.hpp"

namespace kudaku::haptics_study {

LoopSetup make_setup(const RunOptions& o) {
  LoopSetup s;
  s.scene_path = o.scene;
  s.scene_overrides = o.overrides;
  const std::optional<haptics::DeviceProfile> p = haptics::builtin_profile(o.profile);
  if (!p) throw std::invalid_argument("unknown device profile '" + o.profile + "'");
  s.profile = *p;
  if (o.coupling_stiffness) s.profile.coupling_stiffness_n_per_m = *o.coupling_stiffness;
  if (o.coupling_damping) s.profile.coupling_damping_ns_per_m = *o.coupling_damping;
  s.device_mass_kg = hand::device_mass_kg(o.profile).value_or(0.045);
  if (o.grip != "open") {
    s.grip = hand::builtin_grip(o.grip);
    if (!s.grip) throw std::invalid_argument("unknown grip '" + o.grip + "'");
  }
  s.delay_ticks = o.delay_ticks;
  s.duration_s = o.duration_s;
  return s;
}

std::unique_ptr<tool::Motion> make_motion(const RunOptions& o) {
  if (o.motion == "poke") {
    tool::PokeParams p;
    p.start = o.start;
    p.target = o.target;
    p.depth = o.depth_m;
    p.speed = o.speed_m_per_s;
    p.dwell = o.hold_s;
    p.pause = 0.2;
    p.repeat = 1;
    return tool::make_poke(p);
  }
  if (o.motion == "press") {
    tool::PressParams p;
    p.start = o.start;
    p.target = o.target;
    p.depth = o.depth_m;
    p.speed = o.speed_m_per_s;
    p.hold = o.hold_s;
    return tool::make_press(p);
  }
  if (o.motion == "sweep") {
    tool::SweepParams p;
    p.from = o.start;
    p.to = o.target;
    p.speed = o.speed_m_per_s;
    p.cycles = 1;
    return tool::make_sweep(p);
  }
  throw std::invalid_argument("unknown motion '" + o.motion + "'");
}

LoopResult run_once(const RunOptions& o) {
  const std::unique_ptr<tool::Motion> motion = make_motion(o);
  LoopResult r = run_closed_loop(make_setup(o), *motion);
  if (!o.csv.empty()) hand::write_csv(r.trace, o.csv);
  if (!o.plot_prefix.empty()) {
    hand::plot_time(r.trace, motion->describe(), o.plot_prefix + "-time.png");
    hand::plot_force_depth(r.trace, motion->describe(), o.plot_prefix + "-force-depth.png");
  }
  return r;
}

std::string describe(const LoopResult& r) {
  const hand::TraceFigures& f = r.figures;
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "peak |F| %.3f N at %.3f s, %.2f mm below first contact; largest drop within 20 ms "
                "%.3f N (%.0f %% of the force at t %.3f s)\n"
                "energy delivered to the hand %.4f mJ (largest running value %.4f mJ); RMS |F| %.4f N; "
                "contact in %zu of %zu ticks\n"
                "springs %u: yielded %u, broken %u; fragments %u; tool springs yielded %u, broken %u; world finite %s; largest kinetic "
                "energy %.3g J\n"
                "substeps %d; step mean %.1f us, max %.1f us (this machine, not a benchmark)",
                f.peak_force_n, f.peak_t_s, f.peak_depth_m * 1e3, f.largest_drop_n,
                100 * f.largest_drop_share, f.largest_drop_t_s, f.energy_delivered_j * 1e3,
                f.max_energy_delivered_j * 1e3, f.rms_force_n, f.contact_ticks, r.trace.size(),
                r.springs, r.yielded, r.broken, r.fragments, r.tool_yielded, r.tool_broken, r.finite ? "yes" : "NO",
                r.body_kinetic_max_j, r.substeps, r.mean_step_us, r.max_step_us);
  std::string out = buf;
  // The world's kinetic energy, mean per second of the run: energy pumped in shows as growth.
  out += "\nkinetic energy per second [uJ]:";
  for (std::size_t b = 0; b + 1000 <= r.kinetic_j.size(); b += 1000) {
    double sum = 0;
    for (std::size_t i = b; i < b + 1000; ++i) sum += r.kinetic_j[i];
    std::snprintf(buf, sizeof buf, " %.3g", sum / 1000 * 1e6);
    out += buf;
  }
  return out;
}

double tail_peak_to_peak_n(const hand::Trace& trace, std::size_t window) {
  if (trace.empty()) return 0;
  const std::size_t b = trace.size() > window ? trace.size() - window : 0;
  double lo = 1e300, hi = -1e300;
  for (std::size_t i = b; i < trace.size(); ++i) {
    const double f = client::norm(trace[i].force_n);
    lo = std::min(lo, f);
    hi = std::max(hi, f);
  }
  return hi - lo;
}

bool run_study(const RunOptions& base, const std::string& out_dir, std::ostream& log) {
  (void)base;
  (void)out_dir;
  log << "not yet\n";
  return false;
}

}  // namespace kudaku::haptics_study
