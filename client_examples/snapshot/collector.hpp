// What kudaku-snapshot decides, without DDS or drawing: which ticks to draw and when every body's
// BodyState of such a tick (same tick, same generation as its topology) has arrived. States are
// applied to a viewer::ViewerModel (the viewer's generation and size checks) and, for ticks still
// wanted, copied into a per-tick set until it is complete.
#pragma once

#include "viewer/viewer_model.hpp"

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace kudaku::snapshot {

struct Plan {
  /// Explicit ticks (--at-ticks), each drawn at the first complete tick >= it.
  std::vector<uint64_t> at_ticks;
  /// Draw each multiple of this (--every-ticks; 0: not used), at the first complete tick >= it.
  uint64_t every_ticks = 0;
  /// Files to write before finishing (0: as many as at_ticks, or unbounded with every_ticks).
  uint64_t count = 0;
};

/// One complete tick: the bodies of one generation, each with its state of that tick.
struct Snapshot {
  uint64_t tick = 0;
  uint32_t generation = 0;
  std::vector<viewer::Body> bodies;  ///< in body id order
  /// Per body (same order): its surface when one is held for it (kudaku/BodySurface, the newest
  /// applied when the tick completed), else empty (drawn as its wire frame).
  std::vector<std::vector<client::SurfaceTri>> surfaces;
  std::vector<uint64_t> requested;   ///< the --at-ticks / multiples this snapshot satisfies
};

class Collector {
 public:
  explicit Collector(Plan plan);

  void apply_topology(const kudaku_BodyTopology& t) { model_.apply_topology(t); }
  /// A BodySurface sample, taken in order (docs/protocol.md, "BodySurface").
  void apply_surface(const kudaku_BodySurface& s) { (void)model_.apply_surface(s); }
  /// Applies the state; returns a snapshot when this sample completed a wanted tick.
  std::optional<Snapshot> apply_state(const kudaku_BodyState& s);

  /// True when every file asked for has been produced (or its tick was already past).
  bool done() const;
  /// Requested ticks that had passed before any state was seen ("already past").
  const std::vector<uint64_t>& past() const { return past_; }
  /// Ticks still wanted (for messages).
  std::vector<uint64_t> pending_targets() const;
  /// Newest tick and generation seen in a BodyState (0, 0 before any).
  uint64_t last_tick() const { return last_tick_; }
  uint32_t last_generation() const { return last_generation_; }
  bool seen_state() const { return seen_state_; }
  uint64_t written() const { return written_; }
  const viewer::ViewerModel& model() const { return model_; }

 private:
  bool wanted(uint64_t tick) const;
  std::vector<uint64_t> satisfied_by(uint64_t tick) const;
  void start_generation(uint32_t generation, uint64_t first_tick);

  Plan plan_;
  viewer::ViewerModel model_;
  std::set<uint64_t> targets_;          ///< at_ticks still wanted
  std::optional<uint64_t> next_every_;  ///< next multiple wanted (every_ticks)
  std::vector<uint64_t> past_;
  bool seen_state_ = false;
  uint64_t last_tick_ = 0;
  uint32_t last_generation_ = 0;
  uint64_t gen_first_tick_ = 0;
  uint64_t written_ = 0;
  /// Body ids that sent a state in the current generation (a topology may still be on its way).
  std::set<uint32_t> state_ids_;
  /// Per wanted tick of the current generation: the bodies whose state of that tick arrived.
  std::map<uint64_t, std::map<uint32_t, viewer::Body>> partial_;
};

/// Parses "T1,T2,..." (non-negative integers). Throws std::invalid_argument.
std::vector<uint64_t> parse_ticks(const std::string& s);
/// Parses "WxH". Throws std::invalid_argument.
std::pair<int, int> parse_size(const std::string& s);
/// Parses "AZ,EL" in degrees. Throws std::invalid_argument.
std::pair<double, double> parse_view(const std::string& s);

}  // namespace kudaku::snapshot
