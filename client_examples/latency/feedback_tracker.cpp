#include "latency/feedback_tracker.hpp"

namespace kudaku::latency {

FeedbackEvent FeedbackTracker::add(uint64_t tick, uint64_t applied_seq) noexcept {
  FeedbackEvent e;
  if (!have_tick_) {
    have_tick_ = true;
    e.first = true;
  } else if (tick == last_tick_) {
    ++counters_.duplicates;
    return e;
  } else if (tick < last_tick_) {
    // Ticks count from 0 after every reset or load: a small tick after a large one is a restart;
    // an older tick close to the newest is a late, out-of-order sample.
    if (last_tick_ - tick < 64 && tick > 64) {
      ++counters_.duplicates;
      return e;
    }
    e.restarted = true;
    e.first = true;
    ++counters_.restarts;
  } else {
    e.lost_before = tick - last_tick_ - 1;
  }
  last_tick_ = tick;
  e.counted = true;
  ++counters_.received;
  counters_.lost += e.lost_before;

  if (applied_seq >= first_seq_ && applied_seq > last_applied_) {
    e.new_applied = true;
    ++counters_.applied;
    if (last_applied_ != 0) {
      const uint64_t skipped = applied_seq - last_applied_ - 1;
      if (e.lost_before == 0 && !e.first) {
        e.superseded = skipped;
        counters_.superseded += skipped;
      } else {
        e.unknown = skipped;
        counters_.unknown += skipped;
      }
    }
    last_applied_ = applied_seq;
  }
  return e;
}

}  // namespace kudaku::latency
