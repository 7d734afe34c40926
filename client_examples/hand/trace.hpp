// A closed-loop run tick by tick (pose, force, energy), written as CSV and drawn as PNG charts
// (docs/haptics.md). Used by kudaku-tool --hand and by kudaku-haptics (the offline study).
#pragma once

#include "kudaku_client/vec.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace kudaku::hand {

using client::Vec3;

struct TraceRow {
  double t_s = 0;
  Vec3 reference_m;   ///< where the hand means to be (the script)
  Vec3 position_m;    ///< the handle: what the device sends as its pose
  Vec3 velocity_m_per_s;
  Vec3 force_n;       ///< what the device renders this period
  double energy_j = 0;  ///< work of the rendered force on the handle since the start
  std::uint32_t contacts = 0;
  std::uint32_t flags = 0;
  std::int64_t yielded = -1, broken = -1, fragments = -1;  ///< of the bodies touched; -1: unknown
  /// kudaku-tool: the phase lock's lead of the command sent this tick [us]; 0: sent on the free
  /// clock (before the lock, or --no-phase-lock, or the offline study).
  double lead_us = 0;
  /// kudaku-tool: the age of the feedback rendered this period, from sending the pose it applied
  /// to receiving it [us]; -1: none yet (and in the offline study).
  double feedback_age_us = -1;
};

using Trace = std::vector<TraceRow>;

/// The CSV: a header line, then one row per tick (%.9g). Throws std::runtime_error naming the
/// file when it cannot be written completely.
void write_csv(const Trace& trace, const std::string& path);

/// Depth along -z past the handle's height at the first tick with contact [m], per row (0 before
/// the first contact); the axis of force-depth curves.
std::vector<double> depth_below_first_contact_m(const Trace& trace);

/// The rows of the first contact episode: from the first tick with contact until the handle is
/// back above the height of that first contact (or the end). Empty without contact.
Trace first_contact_episode(const Trace& trace);

/// What happened in a trace: the peak force and the largest fall of |F| within `window_ticks`
/// after a tick (a fracture felt as a drop), and the energy figures.
struct TraceFigures {
  double peak_force_n = 0;
  double peak_t_s = 0;
  double peak_depth_m = 0;           ///< depth_below_first_contact_m at the peak
  double largest_drop_n = 0;         ///< max over ticks i of |F_i| - min |F| in (i, i + window]
  double largest_drop_share = 0;     ///< that drop / |F_i|, for the tick with the largest share
  double largest_drop_t_s = 0;       ///<   among ticks with |F_i| >= half the peak
  double energy_delivered_j = 0;     ///< at the end
  double max_energy_delivered_j = 0; ///< the largest running value
  double rms_force_n = 0;
  std::size_t contact_ticks = 0;
};
TraceFigures figures(const Trace& trace, std::size_t drop_window_ticks = 20);

/// Three stacked panels over time: height (reference and handle), |F| and F_z, the energy
/// delivered. Throws what kudaku::chart throws.
void plot_time(const Trace& trace, const std::string& title, const std::string& path);
/// |F| against depth below the first contact [mm]. Throws what kudaku::chart throws.
void plot_force_depth(const Trace& trace, const std::string& title, const std::string& path);

}  // namespace kudaku::hand
