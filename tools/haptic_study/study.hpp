// The measurements of docs/haptics.md on top of run_closed_loop: one configurable run, and the
// whole study (force against depth per material and profile, free-space drag, the Z-width
// search, the energy of pokes and of the 30 s press), written as CSV, PNG and summary.md.
#pragma once

#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "haptic_study/closed_loop.hpp"

namespace kudaku::haptics_study {

struct RunOptions {
  std::string source_dir = KUDAKU_SOURCE_DIR;
  std::string scene = std::string(KUDAKU_SOURCE_DIR) + "/config/scenes/poke.yaml";
  std::vector<std::string> overrides;
  std::string profile = "touch";
  std::string grip = "relaxed";             ///< relaxed, stiff, open
  std::optional<double> coupling_stiffness, coupling_damping;
  int delay_ticks = 1;
  int threads = 1;
  std::string motion = "poke";              ///< poke, press, sweep
  client::Vec3 start{0.0021, -0.0013, 0.07}, target{0.0021, -0.0013, 0.049};
  double depth_m = 0.005, speed_m_per_s = 0.02, hold_s = 0.5, duration_s = 0;
  int cycles = 1;                           ///< sweep: there-and-back cycles
  std::string csv, plot_prefix;
  bool quick = false;
};

/// The LoopSetup and the motion of `o` (throws std::invalid_argument for an unknown profile,
/// grip or motion).
LoopSetup make_setup(const RunOptions& o);
std::unique_ptr<tool::Motion> make_motion(const RunOptions& o);

/// One run; writes o.csv and the plots when set.
LoopResult run_once(const RunOptions& o);

/// The friction felt in a level slide (a sweep): over the level passes of the aim in contact (runs
/// of ticks whose aim moves level, its z change under 1 % of its travel, in one direction), the
/// second half of each (the first holds the turn), the force against the aim's motion over the
/// normal force F_z: the ratio of the sums (mean sideways over mean normal), and its range tick by
/// tick.
struct SlideFigures {
  std::size_t passes = 0, ticks = 0;
  double ratio = 0, mean_sideways_n = 0, mean_normal_n = 0;
  double ratio_min = 1e300, ratio_max = -1e300;
  /// The energy delivered to the hand from the aim's first return to its start to the end of the
  /// trace (whole closed cycles of a sweep that ends where it began), and its largest running value.
  bool later_cycles = false;
  double later_cycles_energy_j = 0, later_cycles_max_energy_j = 0;
};
SlideFigures slide_figures(const hand::Trace& trace);

/// x of the aim and the handle, F_x and F_z, and -F_x / F_z over time: a slide along x.
void plot_slide(const hand::Trace& trace, const std::string& title, const std::string& path);

/// A few lines: peak, drop, energy, RMS, breaks, step cost; for a level slide, its SlideFigures.
std::string describe(const LoopResult& r);

/// Whether a held contact oscillates: the peak-to-peak of |F| over the last `window_ticks` of the
/// trace, and true when it exceeds `threshold_n` (sustained oscillation, not a settling
/// transient: the window is the end of a long hold).
double tail_peak_to_peak_n(const hand::Trace& trace, std::size_t window_ticks);

/// RMS |F| over the ticks whose reference velocity has been constant (to 1 %) for at least 50
/// ticks: the steady part of a sweep, without its start and turnarounds; `ticks` gets how many.
double steady_rms_n(const hand::Trace& trace, std::size_t* ticks = nullptr);

/// Every figure of docs/haptics.md into `out_dir`; the summary as Markdown to `log` and to
/// out_dir/summary.md. Returns whether every run stayed finite.
bool run_study(const RunOptions& base, const std::string& out_dir, std::ostream& log);

}  // namespace kudaku::haptics_study
