// The device's phase lock: send each ToolCommand just before the server's tick takes it, with a
// lead that adapts to what the commands did. For any 1 kHz device loop (kudaku-latency's locked
// mode, a device driver, a closed-loop hand model); docs/latency.md, "The phase lock", and
// docs/devices.md.
//
// Use (three threads as in kudaku-latency, or all calls from one thread):
//
//   client::PhaseLock lock;                        // PhaseLockConfig: period, grid, lead
//   // SimStatus reader, every sample:              lock.on_status(status);
//   // ToolFeedback reader, every new sample of the tool that names our writer as its owner:
//   //                                              lock.on_feedback(feedback);
//   // the device loop:
//   while (running) {
//     if (!lock.locked()) { /* send on a free 1 ms schedule until it locks (about 0.1 s) */ }
//     const client::PhaseLock::Slot s = lock.plan(seq + 1, client::monotonic_ns());
//     client::sleep_until_ns(s.send_at_ns);
//     cmd.seq = ++seq; /* sample the pose */ cmd.client_time_ns = client::monotonic_ns();
//     writer.write(cmd);
//   }
//
// - The grid (kudaku_client/tick_grid.hpp) is learnt from SimStatus: each status gives the time
//   its tick was due (the tick's feedback write time, or the status's, minus wake lateness and
//   step compute). Without a SimStatus stream it never locks.
// - plan() picks the first grid deadline at least the lead ahead of now (and after the previous
//   plan's), and returns when to sample and send. The lead per command comes from the lead
//   controller (kudaku_client/lead_controller.hpp), probing a little shorter or longer.
// - on_feedback() tells the controller whether the command planned for the feedback's tick made
//   it (the tick's applied_seq is at least that command's seq) or missed it; lost feedback says
//   nothing. A command never written (a write error) counts as a miss.
// Thread safety: on_status, on_feedback and plan/locked/lead_ns may each run in its own thread
// (one thread per function); snapshots pass through lock-free cells, and no call ever blocks,
// allocates or spins without bound (a reader that catches a snapshot being written uses its
// previous one). stats() may be called from any thread.
#pragma once

#include "kudaku_client/lead_controller.hpp"
#include "kudaku_client/tick_grid.hpp"

#include "kudaku.h"  // generated from idl/kudaku.idl

#include <array>
#include <atomic>
#include <cstdint>

namespace kudaku::client {

struct PhaseLockConfig {
  int64_t period_ns = 1'000'000;  ///< the server's nominal period (also the grid's nominal period)
  TickGridConfig grid;            ///< grid.nominal_period_ns is set to period_ns
  LeadConfig lead;                ///< lead.miss_cost_ns: 0 means one period_ns
  /// A fixed lead instead of an adaptive one (no probing, the controller only counts).
  static PhaseLockConfig fixed(int64_t lead_ns, int64_t period_ns = 1'000'000);
};

class PhaseLock {
 public:
  explicit PhaseLock(const PhaseLockConfig& config = {});
  PhaseLock(const PhaseLock&) = delete;
  PhaseLock& operator=(const PhaseLock&) = delete;

  /// What one SimStatus gave the grid.
  struct Observation {
    bool used = false;       ///< a running or paused server's status: an observation was made
    int64_t deadline_ns = 0; ///< the observed deadline (plus its small one-sided error)
    bool inlier = false;     ///< accepted by the estimator
    double residual_ns = 0;  ///< against the fit after it (valid when locked)
  };
  /// Every SimStatus sample (one thread).
  Observation on_status(const kudaku_SimStatus& status) noexcept;

  /// Every ToolFeedback sample of the tool that names this device's writer as its owner (one
  /// thread). Returns +1 when it told the controller that a planned command made its tick, -1 a
  /// miss, 0 nothing (not locked, or no command was planned for that tick).
  int on_feedback(const kudaku_ToolFeedback& feedback) noexcept;

  bool locked() const noexcept;

  /// Where to send the command with `seq` (the device thread).
  struct Slot {
    int64_t deadline_ns = 0;  ///< the tick deadline aimed at
    int64_t send_at_ns = 0;   ///< deadline_ns - lead_ns: sample and send then
    int64_t lead_ns = 0;      ///< this command's lead (the centre lead +- the probe)
    int arm = 0;              ///< the lead controller's probe arm
    uint64_t skipped = 0;     ///< grid deadlines passed over since the previous plan (0 normally)
  };
  /// The next slot for `seq`, recorded so that its tick's feedback can be judged. Call it once
  /// per command, with strictly increasing seqs. Needs locked() (else returns a slot at now_ns).
  Slot plan(uint64_t seq, int64_t now_ns) noexcept;

  /// The current centre lead [ns].
  int64_t lead_ns() const noexcept { return lead_ns_.load(std::memory_order_relaxed); }
  /// A snapshot of the fitted grid (any thread; a snapshot being written gives the calling
  /// thread's previous one).
  GridFit fit() const noexcept;

  struct Stats {
    uint64_t planned = 0;     ///< plan() calls while locked
    uint64_t made = 0;        ///< planned commands seen applied at their tick
    uint64_t missed = 0;      ///< planned commands whose tick applied an older one
    uint64_t below_bulk = 0;  ///< outcomes where the controller backed off at the full rate
    int64_t lead_min_ns = 0, lead_max_ns = 0;  ///< the centre lead's range since the last reset_stats()
    uint64_t grid_outliers = 0, grid_relocks = 0;
    double period_ns = 0;     ///< the fitted period
  };
  Stats stats() const noexcept;
  /// Zeroes the counters and the lead range (the end of a warm-up); the lock and lead are kept.
  void reset_stats() noexcept;

  const PhaseLockConfig& config() const noexcept { return config_; }

 private:
  // A GridFit published by the status thread: a sequence lock over relaxed atomics.
  class FitCell {
   public:
    void store(const GridFit& f) noexcept;
    bool load(GridFit& out) const noexcept;  ///< false when a write was in progress (retry later)

   private:
    std::atomic<uint32_t> version_{0};
    std::atomic<bool> locked_{false};
    std::atomic<double> period_{0}, anchor_{0};
    std::atomic<int64_t> index_{0};
  };
  // The commands planned, by grid index.
  struct Planned {
    std::atomic<uint64_t> seq{0};  // 0: empty or judged
    std::atomic<int64_t> deadline{0};
    std::atomic<int> arm{0};
  };
  static constexpr std::size_t kPlanned = 64;
  // The feedback write times by tick, for the status observations.
  struct FeedbackTime {
    std::atomic<uint64_t> tick{~uint64_t{0}};
    std::atomic<int64_t> time{0};
  };
  static constexpr std::size_t kFeedbackTimes = 256;

  void note_lead(int64_t lead) noexcept;

  PhaseLockConfig config_;
  // Status thread
  TickGridEstimator grid_;
  uint64_t published_fits_ = ~uint64_t{0};
  bool published_locked_ = false;
  // Feedback thread
  LeadController lead_;
  GridFit feedback_fit_;
  // Device thread
  GridFit device_fit_;
  int64_t last_deadline_ = 0;
  // Shared
  FitCell fit_cell_;
  std::atomic<bool> locked_{false};
  std::atomic<int64_t> lead_ns_;
  std::array<Planned, kPlanned> planned_{};
  std::array<FeedbackTime, kFeedbackTimes> fb_times_{};
  std::atomic<uint64_t> planned_count_{0}, made_{0}, missed_{0}, below_bulk_{0};
  std::atomic<uint64_t> below_bulk_base_{0};
  std::atomic<int64_t> lead_min_, lead_max_;
  std::atomic<uint64_t> outliers_{0}, relocks_{0};
  std::atomic<double> period_{0};
};

}  // namespace kudaku::client
