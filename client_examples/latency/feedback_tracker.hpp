// Bookkeeping of the ToolFeedback stream of one tool, for kudaku-latency: which samples are new,
// lost (gaps in tick), duplicated or from a restarted scene, which command seqs were applied,
// and which were never applied (superseded by a newer one before the server's next tick).
// Pure: it is fed (tick, applied_seq) pairs and counts; the caller measures times.
#pragma once

#include <cstdint>

namespace kudaku::latency {

/// What one feedback sample was.
struct FeedbackEvent {
  bool counted = false;        ///< a new tick (not a duplicate or an older one)
  bool first = false;          ///< the first sample seen (or the first after a restart)
  uint64_t lost_before = 0;    ///< ticks missing between the previous sample and this one
  bool restarted = false;      ///< tick went back: a scene reset or reload; not a loss
  bool new_applied = false;    ///< applied_seq is above every seq seen applied before
  /// Seqs skipped between the previous applied seq and this one while no feedback was lost in
  /// between: commands the server never applied (a newer one arrived before its tick).
  uint64_t superseded = 0;
  /// Seqs skipped across lost feedback: they may have been applied at a tick whose feedback was
  /// lost, so they are not counted as superseded.
  uint64_t unknown = 0;
};

struct FeedbackCounters {
  uint64_t received = 0;      ///< samples of new ticks
  uint64_t lost = 0;          ///< missing ticks between received ones
  uint64_t duplicates = 0;    ///< samples of a tick already seen, or older (out of order)
  uint64_t restarts = 0;      ///< tick went back (scene reset or reload)
  uint64_t applied = 0;       ///< distinct seqs seen applied
  uint64_t superseded = 0;    ///< seqs never applied (see FeedbackEvent::superseded)
  uint64_t unknown = 0;       ///< seqs skipped across lost feedback
};

class FeedbackTracker {
 public:
  /// `first_seq`: the lowest seq this client sends (commands below it are not this client's).
  explicit FeedbackTracker(uint64_t first_seq = 1) : first_seq_(first_seq) {}

  FeedbackEvent add(uint64_t tick, uint64_t applied_seq) noexcept;

  const FeedbackCounters& counters() const noexcept { return counters_; }
  /// Zeroes the counters but keeps the stream state (the end of a warm-up).
  void reset_counters() noexcept { counters_ = {}; }
  uint64_t last_tick() const noexcept { return last_tick_; }
  uint64_t last_applied_seq() const noexcept { return last_applied_; }

 private:
  uint64_t first_seq_;
  bool have_tick_ = false;
  uint64_t last_tick_ = 0;
  uint64_t last_applied_ = 0;  // 0: none of this client's commands applied yet
  FeedbackCounters counters_;
};

}  // namespace kudaku::latency
