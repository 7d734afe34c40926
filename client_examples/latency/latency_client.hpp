// The kudaku-latency run: a 1 kHz haptic device against a running kudaku-server. The device loop
// publishes ToolCommand (a gentle scripted poke, engaged, strictly increasing seq, client_time_ns
// = CLOCK_MONOTONIC when the pose is sampled); one thread receives ToolFeedback and another
// SimStatus, and together they measure what docs/latency.md describes. main.cpp parses options
// into LatencyOptions; tests call run_latency() directly.
#pragma once

#include "latency/feedback_tracker.hpp"
#include "latency/phase_lock.hpp"

#include "dds/kudaku_dds.hpp"

#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

namespace kudaku::latency {

enum class Mode {
  kFree,    ///< the device's own 1 ms schedule (clock_nanosleep, absolute), phase unrelated to the server
  kLocked,  ///< each command sent lead_us before the server's next tick, learned from its stream
};

const char* mode_name(Mode m) noexcept;

struct LatencyOptions {
  Mode mode = Mode::kFree;
  uint32_t tool_id = 1;
  double duration_s = 10.0;      ///< measured time after the warm-up [s]
  double warmup_s = 1.0;         ///< excluded from every figure [s]
  double lead_us = -1;           ///< locked: send this long before the tick [us]; < 0: measured
  int64_t period_ns = 1'000'000; ///< device period; also the nominal server period
  double late_us = 1000;         ///< feedback older than this on arrival is late [us]
  int priority = 0;              ///< SCHED_FIFO priority of the device and receive threads; 0: none
  double wait_server_s = 10.0;   ///< wait this long for the server's reader and writers [s]
  double feedback_deadline_ms = 0;  ///< deadline requested on ToolFeedback [ms]; 0: the preset's
  double amplitude_m = 0.004;    ///< poke depth of the scripted motion [m] (peak-to-peak / 2)
  double motion_period_s = 4.0;  ///< one poke down and up [s]
  double position[3] = {0.0021, -0.0013, 0.064};  ///< top of the motion [m], world frame
};

/// No kudaku-server matched within wait_server_s.
class NoServerError : public std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A distribution summary [us]; exact nearest-rank percentiles of the stored samples.
struct Distribution {
  uint64_t count = 0;
  double min = 0, mean = 0, p50 = 0, p90 = 0, p99 = 0, p999 = 0, max = 0;
  static Distribution of(std::vector<double> us);
};

/// Per-sample records, kept for the charts (time since the measurement start [s]).
struct Traces {
  std::vector<double> latency_t, latency_us;      // per newly applied command
  std::vector<double> status_t, wake_lateness_us, step_compute_us;  // per SimStatus
};

struct LatencyResult {
  Mode mode = Mode::kFree;
  double duration_s = 0, warmup_s = 0;  // as measured
  int64_t period_ns = 0;
  double lead_us = 0;                   // locked: the lead used
  std::string lead_source;              // "option", "measured: p99 of one-way in warm-up"
  int priority = 0;
  bool priority_applied = false;
  std::string priority_note;

  // Commands
  uint64_t first_seq = 1;
  uint64_t sent = 0, write_errors = 0, skipped_cycles = 0;
  uint64_t missed_tick = 0;  // locked: applied at a later tick than the one targeted
  FeedbackCounters feedback;
  uint64_t first_tick = 0, last_tick = 0;  // of the feedback received in the measurement
  uint64_t late = 0;
  double late_us = 0;
  uint64_t feedback_not_ours = 0;  // feedback of the tool whose owner was not our writer

  Distribution latency;       // pose-to-force: feedback receive - applied_client_time_ns
  Distribution wait;          // applying tick's deadline - client_time_ns
  Distribution service;       // feedback receive - applying tick's deadline
  Distribution one_way;       // feedback receive - ToolFeedback.server_time_ns
  Distribution interarrival;  // between consecutive feedback samples
  Distribution jitter;        // |interarrival - period|
  uint64_t negative_latency = 0;  // receive before the echoed client time: a clock error

  // DDS deadline statuses, counted over the measurement
  double feedback_deadline_ms = 0;
  uint64_t feedback_deadline_missed = 0;
  uint64_t command_deadline_offered_missed = 0;

  // The server's own view, from SimStatus
  uint64_t status_received = 0, status_lost = 0;
  Distribution wake_lateness, step_compute;
  uint64_t overruns = 0, overruns_total = 0, rejected_commands = 0, watchdog_events = 0;

  // Phase lock (both modes learn the grid; only locked mode sends by it)
  bool locked = false;
  double period_est_ns = 0, period_ppm = 0;
  double phase_drift_us = 0;  // fitted phase at the end against a nominal-period grid from the start
  Distribution phase_residual;
  uint64_t phase_outliers = 0, phase_relocks = 0;

  Traces traces;
  bool interrupted = false;
};

/// Runs warm-up and measurement, then sends one disengaged command. Throws NoServerError, or
/// dds::DdsError when an entity cannot be created, or std::runtime_error when locked mode cannot
/// lock within 5 s of warm-up.
LatencyResult run_latency(const dds::Participant& participant, const LatencyOptions& options);

}  // namespace kudaku::latency
