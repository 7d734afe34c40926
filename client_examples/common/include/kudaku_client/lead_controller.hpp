// The lead controller: how long before the server's tick deadline a device samples its pose and
// sends the command. Too short a lead and the command misses its tick (the server renders the
// previous pose for another period); too long and every pose is older than it need be. The best
// lead depends on the machine's load from one minute to the next, so it is learnt from what the
// commands did: the feedback of the targeted tick says whether the command made it (docs/latency.md,
// "The adaptive lead").
//
// The controller minimises the expected age of the pose a tick renders,
//     J(lead) = lead + miss_cost * P(miss | lead),
// a miss costing one period by default (the tick renders the previous command's pose). It
// estimates dJ/dlead by probing: each command is sent either probe_ns earlier or later than the
// current lead (chosen from the command's seq by a hash, so both arms see the same load), the miss
// ratio of each arm is tracked as a moving average over `window` outcomes, and
//     dJ/dlead = 1 - miss_cost * (miss_shorter - miss_longer) / (2 * probe_ns).
// The lead moves by -step_ns * dJ/dlead per outcome (a stochastic gradient step), clamped to
// [min_ns, max_ns], so:
// - while longer leads make no difference (commands make their tick either way) the lead is
//   trimmed by step_ns per outcome;
// - when the shorter probe misses more than the longer one by more than the lead costs, it backs
//   off (at most backoff_gain * step_ns per outcome);
// - misses that a longer lead would not have prevented (a stalled receive thread, a server
//   overrun) hit both arms alike and do not move it: the lead does not run away under load;
// - when the longer probe misses more than half of its ticks (moving ratio), or 8 in a row, the
//   lead lies below most of the commands' delays, where both arms miss and their difference says
//   nothing (a sudden slower link, or a start below the delays): it backs off at the full rate
//   until the longer probe makes its tick again. (This assumes that fewer than half of the
//   commands are lost to delays no lead can cover; if more are, the lead ends at max_ns. A stall
//   of the link that holds up 16 commands in a row costs a few microseconds of lead.)
// Pure and deterministic: no clock, no threads, no allocation. Bounded by counts of outcomes,
// never by wall time; kudaku_client/phase_lock.hpp feeds it from the feedback stream.
#pragma once

#include <cstdint>

namespace kudaku::client {

struct LeadConfig {
  int64_t initial_ns = 200'000;  ///< the lead before any outcome [ns]
  int64_t min_ns = 20'000;       ///< lower clamp [ns]
  int64_t max_ns = 500'000;      ///< upper clamp [ns] (half a 1 ms period)
  int64_t probe_ns = 30'000;     ///< each command is sent this much earlier or later [ns]; 0: a fixed lead
  int64_t miss_cost_ns = 1'000'000;  ///< what a missed tick costs in pose age [ns] (one period)
  double step_ns = 120.0;        ///< the lead's change per outcome at |dJ/dlead| = 1 [ns]
  double backoff_gain = 8.0;     ///< the largest back-off, in steps per outcome
  uint32_t window = 512;         ///< outcomes per arm in the moving miss ratio
};

class LeadController {
 public:
  /// Clamps the configuration into a usable one (min <= initial <= max, window >= 1, ...).
  explicit LeadController(const LeadConfig& config = {}) noexcept;

  /// The probe arm of the command with this seq: -1 (shorter) or +1 (longer); 0 when probing is
  /// off. A hash of the seq: reproducible, and independent of any periodic pattern of the load.
  int arm_of(uint64_t seq) const noexcept;
  /// The lead [ns] to send a command of this arm with: lead_ns() + arm * probe_ns, >= 0.
  int64_t lead_for(int arm) const noexcept;
  int64_t lead_for_seq(uint64_t seq) const noexcept { return lead_for(arm_of(seq)); }

  /// The outcome of one command sent with `arm`'s lead: made its targeted tick or not.
  void record(int arm, bool made) noexcept;

  /// The current (centre) lead [ns].
  int64_t lead_ns() const noexcept;
  /// dJ/dlead as last estimated (dimensionless; < 0: a longer lead pays).
  double gradient() const noexcept { return gradient_; }
  /// Moving miss ratio of the shorter (arm -1) or longer (+1) probe; of all commands when probing is off.
  double miss_ratio(int arm) const noexcept;
  uint64_t made() const noexcept { return made_; }
  uint64_t missed() const noexcept { return missed_; }
  /// Outcomes at which the lead backed off at the full rate (the longer probe missing: above).
  uint64_t below_bulk() const noexcept { return below_bulk_; }
  const LeadConfig& config() const noexcept { return config_; }

 private:
  struct Arm {
    double miss = 0;  // moving miss ratio
    uint64_t n = 0;   // outcomes recorded
    void add(bool missed, uint32_t window) noexcept;
  };
  Arm& arm(int a) noexcept { return a < 0 ? shorter_ : longer_; }

  static constexpr uint32_t kBelowBulkRun = 8;  // misses in a row of the longer probe

  LeadConfig config_;
  double lead_ns_ = 0;
  uint32_t longer_run_ = 0;  // the longer probe's current run of misses
  double gradient_ = 0;
  Arm shorter_, longer_;
  uint64_t made_ = 0, missed_ = 0, below_bulk_ = 0;
};

}  // namespace kudaku::client
