// What kudaku-tool measures while it runs, and the summary it prints and writes as JSON.
// Pure bookkeeping (no clock, no DDS): the client feeds it samples and receive times.
#pragma once

#include "kudaku_client/stats.hpp"
#include "kudaku_client/vec.hpp"

#include "kudaku.h"

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <cstdio>
#include <string>

namespace kudaku::tool {

/// The ToolFeedback flag bits, in bit order, with their protocol names.
inline constexpr std::array<std::pair<uint32_t, const char*>, 9> kFlagNames = {{
    {kudaku_TOOL_FLAG_CLAMPED, "CLAMPED"},
    {kudaku_TOOL_FLAG_WATCHDOG, "WATCHDOG"},
    {kudaku_TOOL_FLAG_REJECTED_INPUT, "REJECTED_INPUT"},
    {kudaku_TOOL_FLAG_DISENGAGED, "DISENGAGED"},
    {kudaku_TOOL_FLAG_RATE_LIMITED, "RATE_LIMITED"},
    {kudaku_TOOL_FLAG_ENGAGING, "ENGAGING"},
    {kudaku_TOOL_FLAG_HOLD, "HOLD"},
    {kudaku_TOOL_FLAG_UNOWNED, "UNOWNED"},
    {kudaku_TOOL_FLAG_FOREIGN_INPUT, "FOREIGN_INPUT"},
}};

/// "CLAMPED|WATCHDOG", "" for 0; unknown bits as "0x..".
std::string flag_string(uint32_t flags);

/// Commands the client wrote.
struct CommandCounters {
  uint64_t sent = 0;            // written successfully
  uint64_t write_errors = 0;    // dds_write failed
  uint64_t disengaged = 0;      // of those sent, with engaged = false
  uint64_t skipped_deadlines = 0;  // schedule deadlines skipped after late wake-ups
  uint64_t last_seq = 0;
  int64_t first_ns = 0;         // client_time_ns of the first and last command
  int64_t last_ns = 0;
};

/// Feedback of the client's tool: counts, rate, force, contacts, flags, latency, seq echo.
class FeedbackStats {
 public:
  /// `fb` arrived at `receive_ns` (CLOCK_MONOTONIC); `last_sent_seq` is the newest seq the client
  /// had written by then (an applied_seq above it is an echo error); `ours`: its owner is the
  /// client's writer (kudaku_client/ownership.hpp). Feedback that is not ours is rendered as
  /// zero force and its seq echo is not checked (it echoes another writer's seq).
  void add(const kudaku_ToolFeedback& fb, int64_t receive_ns, uint64_t last_sent_seq,
           bool ours = true) noexcept;

  uint64_t received() const noexcept { return received_; }
  /// Feedback samples per second between the first and the last one; 0 with fewer than 2.
  double rate_hz() const noexcept;
  /// Ticks missing between consecutive samples (tick gaps; a lower tick, e.g. after a reset,
  /// starts over and is counted in tick_restarts()).
  uint64_t ticks_lost() const noexcept { return ticks_lost_; }
  uint64_t tick_restarts() const noexcept { return tick_restarts_; }
  uint64_t first_tick() const noexcept { return first_tick_; }
  uint64_t last_tick() const noexcept { return last_tick_; }

  /// Samples whose owner was not the client's writer (another device, or no owner yet).
  uint64_t not_ours() const noexcept { return not_ours_; }
  /// |force| the device renders [N] over all samples (zero for those not ours); |torque| [N m].
  const client::RunningStats& force() const noexcept { return force_; }
  const client::RunningStats& torque() const noexcept { return torque_; }
  /// Samples with contact_count > 0, and the largest contact_count.
  uint64_t contact_ticks() const noexcept { return contact_ticks_; }
  uint32_t max_contacts() const noexcept { return max_contacts_; }

  /// Command-to-feedback latency: receive time - applied_client_time_ns, taken once per applied
  /// seq (at the first feedback that echoes it; later ticks re-applying the same command would
  /// only add the client's own period).
  const client::LatencyHistogram& latency() const noexcept { return latency_; }
  int64_t last_latency_ns() const noexcept { return last_latency_ns_; }

  /// Samples with each flag of kFlagNames (same order), and every bit seen.
  const std::array<uint64_t, kFlagNames.size()>& flag_counts() const noexcept { return flag_counts_; }
  uint32_t flags_seen() const noexcept { return flags_seen_; }

  uint64_t last_applied_seq() const noexcept { return last_applied_seq_; }
  /// Samples whose applied_seq went backwards or named a seq the client had not sent.
  uint64_t seq_echo_errors() const noexcept { return seq_echo_errors_; }
  /// Samples with applied_seq 0 (the server had applied no command of ours yet).
  uint64_t no_command_yet() const noexcept { return no_command_yet_; }

  /// The newest sample (undefined while received() == 0).
  const kudaku_ToolFeedback& last() const noexcept { return last_; }

 private:
  uint64_t received_ = 0;
  int64_t first_receive_ns_ = 0, last_receive_ns_ = 0;
  uint64_t first_tick_ = 0, last_tick_ = 0, ticks_lost_ = 0, tick_restarts_ = 0;
  client::RunningStats force_, torque_;
  uint64_t contact_ticks_ = 0;
  uint32_t max_contacts_ = 0;
  client::LatencyHistogram latency_{200'000};
  int64_t last_latency_ns_ = 0;
  std::array<uint64_t, kFlagNames.size()> flag_counts_{};
  uint32_t flags_seen_ = 0;
  uint64_t last_applied_seq_ = 0, seq_echo_errors_ = 0, no_command_yet_ = 0, not_ours_ = 0;
  kudaku_ToolFeedback last_{};
};

/// The stdin source's counters.
struct StdinCounters {
  uint64_t lines = 0;          // lines read (including comments and blanks)
  uint64_t poses = 0;          // valid pose lines
  uint64_t bad_lines = 0;      // reported and skipped
  uint64_t renormalized = 0;   // poses whose quaternion was normalized
  uint64_t stale_ticks = 0;    // ticks sent disengaged because no fresh line arrived in time
  uint64_t underruns = 0;      // paced mode: ticks with no queued line (last pose repeated)
};

/// What the tool did to the bodies it touched (from kudaku/BodyState of the other bodies).
struct BodyCounters {
  bool seen = false;           // a BodyState of another body arrived
  uint64_t yielded = 0;        // springs that carry a plastic set (largest count seen)
  uint64_t broken = 0;         // springs broken
  uint64_t fragments = 0;      // connected pieces of those bodies (sum over the bodies)
  uint64_t bodies = 0;
};

/// --hand: the device cycle's phase lock to the server's ticks (kudaku_client/phase_lock.hpp,
/// docs/haptics.md "The device cycle").
struct PhaseLockSummary {
  bool on = false;                 // asked for (--hand without --no-phase-lock)
  bool locked_at_end = false;      // the grid was locked when the loop ended
  double locked_after_s = -1;      // from the start to the first command sent at a lock slot; -1 never
  uint64_t commands_locked = 0;    // sent at a lock slot (the lead before the tick aimed at)
  uint64_t commands_free = 0;      // sent on the free clock (before the lock, or with it off)
  uint64_t made = 0;               // locked commands seen applied by the tick they aimed at
  uint64_t missed = 0;             // ... whose tick applied an older command
  uint64_t skipped_slots = 0;      // ticks passed over after late wake-ups
  uint64_t grid_relocks = 0, grid_outliers = 0;
  double lead_us = 0, lead_min_us = 0, lead_max_us = 0;  // the adaptive lead: at the end, range
  double period_ns = 0;            // the fitted tick period
};

/// --hand: the closed-loop hand model's figures (docs/haptics.md).
struct HandSummary {
  bool on = false;
  std::string grip;
  double moving_mass_kg = 0;            // device + hand
  double energy_delivered_j = 0;        // integral of F . v over the handle's motion
  double energy_in_j = 0;               // its positive part per period
  double peak_force_n = 0;
  double largest_drop_share = 0;        // the largest fall of |F| within 20 ms, as a share
  double largest_drop_n = 0;
  double largest_drop_t_s = 0;
  PhaseLockSummary lock;
  /// Pose to force as the hand loop sees it, once per command the server applied: from sending
  /// the pose (client_time_ns) to receiving the first feedback that applied it, for the commands
  /// sent at a lock slot and those sent on the free clock.
  client::LatencyHistogram pose_to_force_locked{200'000}, pose_to_force_free{200'000};
  uint64_t applied = 0;            // commands seen applied (new applied_seq of our feedback)
  uint64_t applied_not_sent = 0;   // of those, with a seq this client never wrote (must be 0)
  uint64_t trace_rows = 0;
  bool trace_truncated = false;
  std::string csv, plot, force_depth_plot;  // files written ("" none)
};

struct RunSummary {
  uint32_t tool_id = 0;
  std::string motion;          // the motion's describe()
  double rate_hz = 0;
  std::string end_reason;      // "motion finished", "duration reached", "interrupted (SIGINT)", ...
  bool interrupted = false;
  CommandCounters commands;
  FeedbackStats feedback;
  uint64_t feedback_deadline_missed = 0;  // requested_deadline_missed on the feedback reader
  bool stdin_mode = false;
  StdinCounters stdin_counters;
  BodyCounters bodies;
  HandSummary hand;
};

/// Wall time [s] from the first to the last command.
double command_span_s(const CommandCounters& c);

/// The JSON form (documented in docs/devices.md, "The summary"). Units are in the key names.
nlohmann::json summary_json(const RunSummary& s);

/// The human form, a few lines.
void print_summary(std::FILE* out, const RunSummary& s);

}  // namespace kudaku::tool
