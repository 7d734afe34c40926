#include "latency/report.hpp"

#include <cinttypes>

namespace kudaku::latency {

namespace {

nlohmann::json dist_json(const Distribution& d) {
  return {{"count", d.count}, {"min", d.min}, {"mean", d.mean}, {"p50", d.p50}, {"p90", d.p90},
          {"p99", d.p99},     {"p99_9", d.p999}, {"max", d.max}};
}

void print_dist(std::FILE* out, const char* name, const Distribution& d) {
  std::fprintf(out, "  %-28s %8.1f %8.1f %8.1f %8.1f %8.1f  (%" PRIu64 ")\n", name, d.p50, d.p90,
               d.p99, d.p999, d.max, d.count);
}

}  // namespace

nlohmann::json result_json(const LatencyResult& r) {
  using nlohmann::json;
  json j;
  j["mode"] = mode_name(r.mode);
  j["duration_s"] = r.duration_s;
  j["warmup_s"] = r.warmup_s;
  j["period_ns"] = r.period_ns;
  j["lead_us"] = r.mode == Mode::kLocked ? json(r.lead_us) : json(nullptr);
  j["lead_source"] = r.mode == Mode::kLocked ? json(r.lead_source) : json(nullptr);
  j["priority"] = {{"requested", r.priority}, {"applied", r.priority_applied},
                   {"note", r.priority_note}};
  j["interrupted"] = r.interrupted;
  j["commands"] = {{"first_seq", r.first_seq},
                   {"sent", r.sent},
                   {"applied", r.feedback.applied},
                   {"superseded", r.feedback.superseded},
                   {"unknown_across_lost_feedback", r.feedback.unknown},
                   {"write_errors", r.write_errors},
                   {"skipped_cycles", r.skipped_cycles},
                   {"missed_tick", r.mode == Mode::kLocked ? json(r.missed_tick) : json(nullptr)}};
  j["feedback"] = {{"received", r.feedback.received},
                   {"first_tick", r.first_tick},
                   {"last_tick", r.last_tick},
                   {"lost", r.feedback.lost},
                   {"duplicates", r.feedback.duplicates},
                   {"restarts", r.feedback.restarts},
                   {"late", r.late},
                   {"not_ours", r.feedback_not_ours},
                   {"late_threshold_us", r.late_us}};
  j["latency_us"] = dist_json(r.latency);
  j["negative_latency"] = r.negative_latency;
  j["wait_us"] = dist_json(r.wait);
  j["service_us"] = dist_json(r.service);
  j["one_way_us"] = dist_json(r.one_way);
  j["interarrival_us"] = dist_json(r.interarrival);
  j["jitter_us"] = dist_json(r.jitter);
  j["deadline_missed"] = {{"feedback_reader", r.feedback_deadline_missed},
                          {"feedback_deadline_ms", r.feedback_deadline_ms},
                          {"status_reader", nullptr},
                          {"command_writer_offered", r.command_deadline_offered_missed}};
  j["server"] = {{"status_received", r.status_received},
                 {"status_lost", r.status_lost},
                 {"wake_lateness_us", dist_json(r.wake_lateness)},
                 {"step_compute_us", dist_json(r.step_compute)},
                 {"overruns", r.overruns},
                 {"overruns_total", r.overruns_total},
                 {"rejected_commands", r.rejected_commands},
                 {"watchdog_events", r.watchdog_events}};
  j["phase_lock"] = {{"locked", r.locked},
                     {"period_ns", r.period_est_ns},
                     {"period_ppm", r.period_ppm},
                     {"phase_drift_us", r.phase_drift_us},
                     {"residual_us", dist_json(r.phase_residual)},
                     {"outliers", r.phase_outliers},
                     {"relocks", r.phase_relocks}};
  return j;
}

void print_result(std::FILE* out, const LatencyResult& r) {
  std::fprintf(out, "kudaku-latency: mode %s, %.1f s measured after %.1f s warm-up, period %.0f us",
               mode_name(r.mode), r.duration_s, r.warmup_s, static_cast<double>(r.period_ns) * 1e-3);
  if (r.mode == Mode::kLocked) std::fprintf(out, ", lead %.0f us (%s)", r.lead_us, r.lead_source.c_str());
  std::fprintf(out, "\n  priority: %s\n",
               r.priority <= 0 ? "SCHED_OTHER"
               : r.priority_applied ? ("SCHED_FIFO " + std::to_string(r.priority)).c_str()
                                    : r.priority_note.c_str());
  std::fprintf(out, "  %-28s %8s %8s %8s %8s %8s  (count)\n", "[us]", "p50", "p90", "p99",
               "p99.9", "max");
  print_dist(out, "pose-to-force latency", r.latency);
  print_dist(out, "  wait for the tick", r.wait);
  print_dist(out, "  tick + return (service)", r.service);
  print_dist(out, "feedback one-way", r.one_way);
  print_dist(out, "feedback inter-arrival", r.interarrival);
  print_dist(out, "feedback jitter |dt - T|", r.jitter);
  print_dist(out, "server wake lateness", r.wake_lateness);
  print_dist(out, "server step compute", r.step_compute);
  print_dist(out, "phase-lock residual", r.phase_residual);
  std::fprintf(out,
               "  commands: %" PRIu64 " sent, %" PRIu64 " applied, %" PRIu64 " superseded, %" PRIu64
               " unknown (across lost feedback), %" PRIu64 " skipped cycles, %" PRIu64 " write errors",
               r.sent, r.feedback.applied, r.feedback.superseded, r.feedback.unknown,
               r.skipped_cycles, r.write_errors);
  if (r.mode == Mode::kLocked) std::fprintf(out, ", %" PRIu64 " missed their tick", r.missed_tick);
  std::fprintf(out,
               "\n  feedback: %" PRIu64 " received, %" PRIu64 " lost, %" PRIu64
               " late (> %.0f us), %" PRIu64 " duplicates\n",
               r.feedback.received, r.feedback.lost, r.late, r.late_us, r.feedback.duplicates);
  std::fprintf(out,
               "  deadline missed: feedback reader %" PRIu64 " (%.1f ms), command writer %" PRIu64
               "\n",
               r.feedback_deadline_missed, r.feedback_deadline_ms, r.command_deadline_offered_missed);
  std::fprintf(out,
               "  server: %" PRIu64 " status received, %" PRIu64 " lost, %" PRIu64
               " overruns (%" PRIu64 " since start), %" PRIu64 " rejected, %" PRIu64 " watchdog\n",
               r.status_received, r.status_lost, r.overruns, r.overruns_total, r.rejected_commands,
               r.watchdog_events);
  std::fprintf(out,
               "  phase lock: %s, period %.2f ns (%+.1f ppm), drift %+.2f us, %" PRIu64
               " outliers, %" PRIu64 " relocks\n",
               r.locked ? "locked" : "not locked", r.period_est_ns, r.period_ppm, r.phase_drift_us,
               r.phase_outliers, r.phase_relocks);
  if (r.negative_latency)
    std::fprintf(out, "  WARNING: %" PRIu64 " negative latencies (clock error)\n", r.negative_latency);
}

}  // namespace kudaku::latency
