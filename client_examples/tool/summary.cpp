#include "tool/summary.hpp"

#include <cmath>

namespace kudaku::tool {

std::string flag_string(uint32_t flags) {
  std::string s;
  uint32_t known = 0;
  for (const auto& [bit, name] : kFlagNames) {
    known |= bit;
    if (flags & bit) {
      if (!s.empty()) s += '|';
      s += name;
    }
  }
  if (const uint32_t unknown = flags & ~known; unknown != 0) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "0x%x", unknown);
    if (!s.empty()) s += '|';
    s += buf;
  }
  return s;
}

namespace {
double magnitude(const double v[3]) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }
double us(int64_t ns) { return static_cast<double>(ns) * 1e-3; }
nlohmann::json histogram_json(const client::LatencyHistogram& l) {
  return {{"samples", l.count()},           {"min", us(l.min_ns())},
          {"p50", us(l.percentile_ns(50))}, {"p99", us(l.percentile_ns(99))},
          {"max", us(l.max_ns())},          {"mean", l.mean_ns() * 1e-3}};
}
}  // namespace

void FeedbackStats::add(const kudaku_ToolFeedback& fb, int64_t receive_ns,
                        uint64_t last_sent_seq, bool ours) noexcept {
  if (received_ == 0) {
    first_receive_ns_ = receive_ns;
    first_tick_ = fb.tick;
  } else if (fb.tick > last_tick_) {
    ticks_lost_ += fb.tick - last_tick_ - 1;
  } else {
    ++tick_restarts_;  // same or lower tick: a reset, a reload or a restarted server
  }
  last_tick_ = fb.tick;
  last_receive_ns_ = receive_ns;
  ++received_;

  force_.add(ours ? magnitude(fb.force) : 0.0);
  torque_.add(ours ? magnitude(fb.torque) : 0.0);
  if (fb.contact_count > 0) ++contact_ticks_;
  if (fb.contact_count > max_contacts_) max_contacts_ = fb.contact_count;
  for (std::size_t i = 0; i < kFlagNames.size(); ++i)
    if (fb.flags & kFlagNames[i].first) ++flag_counts_[i];
  flags_seen_ |= fb.flags;

  if (!ours) {
    ++not_ours_;
  } else if (fb.applied_seq == 0) {
    ++no_command_yet_;
  } else if (fb.applied_seq > last_sent_seq || fb.applied_seq < last_applied_seq_) {
    ++seq_echo_errors_;
  } else if (fb.applied_seq > last_applied_seq_) {
    last_applied_seq_ = fb.applied_seq;
    last_latency_ns_ = receive_ns - fb.applied_client_time_ns;
    latency_.add(last_latency_ns_);
  }
  last_ = fb;
}

double FeedbackStats::rate_hz() const noexcept {
  if (received_ < 2 || last_receive_ns_ <= first_receive_ns_) return 0.0;
  return static_cast<double>(received_ - 1) * 1e9 /
         static_cast<double>(last_receive_ns_ - first_receive_ns_);
}

double command_span_s(const CommandCounters& c) {
  return c.sent > 1 ? static_cast<double>(c.last_ns - c.first_ns) * 1e-9 : 0.0;
}

nlohmann::json summary_json(const RunSummary& s) {
  using nlohmann::json;
  const FeedbackStats& f = s.feedback;
  json flags = json::object();
  json seen = json::array();
  for (std::size_t i = 0; i < kFlagNames.size(); ++i) {
    flags[kFlagNames[i].second] = f.flag_counts()[i];
    if (f.flags_seen() & kFlagNames[i].first) seen.push_back(kFlagNames[i].second);
  }
  json j;
  j["tool_id"] = s.tool_id;
  j["motion"] = s.motion;
  j["rate_hz"] = s.rate_hz;
  j["end_reason"] = s.end_reason;
  j["interrupted"] = s.interrupted;
  j["commands"] = {{"sent", s.commands.sent},
                   {"write_errors", s.commands.write_errors},
                   {"disengaged", s.commands.disengaged},
                   {"skipped_deadlines", s.commands.skipped_deadlines},
                   {"last_seq", s.commands.last_seq},
                   {"span_s", command_span_s(s.commands)},
                   {"rate_hz", command_span_s(s.commands) > 0
                                   ? static_cast<double>(s.commands.sent - 1) /
                                         command_span_s(s.commands)
                                   : 0.0}};
  j["feedback"] = {{"received", f.received()},
                   {"rate_hz", f.rate_hz()},
                   {"first_tick", f.first_tick()},
                   {"last_tick", f.last_tick()},
                   {"ticks_lost", f.ticks_lost()},
                   {"tick_restarts", f.tick_restarts()},
                   {"deadline_missed", s.feedback_deadline_missed},
                   {"no_command_yet", f.no_command_yet()},
                   {"not_ours", f.not_ours()},
                   {"last_applied_seq", f.last_applied_seq()},
                   {"seq_echo_errors", f.seq_echo_errors()}};
  j["force_N"] = {{"min", f.force().min()}, {"max", f.force().max()}, {"mean", f.force().mean()}};
  j["torque_N_m"] = {
      {"min", f.torque().min()}, {"max", f.torque().max()}, {"mean", f.torque().mean()}};
  j["contacts"] = {{"ticks", f.contact_ticks()}, {"max", f.max_contacts()}};
  const client::LatencyHistogram& l = f.latency();
  j["latency_us"] = histogram_json(l);
  j["flags"] = {{"counts", flags}, {"seen", seen}};
  if (s.bodies.seen) {
    j["bodies"] = {{"count", s.bodies.bodies},   {"springs_yielded", s.bodies.yielded},
                   {"springs_broken", s.bodies.broken}, {"fragments", s.bodies.fragments}};
  }
  if (s.hand.on) {
    const HandSummary& h = s.hand;
    j["hand"] = {{"grip", h.grip},
                 {"moving_mass_kg", h.moving_mass_kg},
                 {"energy_delivered_J", h.energy_delivered_j},
                 {"energy_in_J", h.energy_in_j},
                 {"peak_force_N", h.peak_force_n},
                 {"largest_drop_20ms_N", h.largest_drop_n},
                 {"largest_drop_20ms_share", h.largest_drop_share},
                 {"largest_drop_t_s", h.largest_drop_t_s},
                 {"applied_commands", h.applied},
                 {"applied_not_sent", h.applied_not_sent},
                 {"pose_to_force_us", {{"locked", histogram_json(h.pose_to_force_locked)},
                                       {"free", histogram_json(h.pose_to_force_free)}}},
                 {"phase_lock", {{"on", h.lock.on},
                                 {"locked_at_end", h.lock.locked_at_end},
                                 {"locked_after_s", h.lock.locked_after_s},
                                 {"commands_locked", h.lock.commands_locked},
                                 {"commands_free", h.lock.commands_free},
                                 {"made", h.lock.made},
                                 {"missed", h.lock.missed},
                                 {"skipped_slots", h.lock.skipped_slots},
                                 {"grid_relocks", h.lock.grid_relocks},
                                 {"grid_outliers", h.lock.grid_outliers},
                                 {"lead_us", h.lock.lead_us},
                                 {"lead_min_us", h.lock.lead_min_us},
                                 {"lead_max_us", h.lock.lead_max_us},
                                 {"period_ns", h.lock.period_ns}}},
                 {"trace_rows", h.trace_rows},
                 {"trace_truncated", h.trace_truncated},
                 {"csv", h.csv},
                 {"plot", h.plot},
                 {"force_depth_plot", h.force_depth_plot}};
  }
  if (s.stdin_mode) {
    const StdinCounters& c = s.stdin_counters;
    j["stdin"] = {{"lines", c.lines},           {"poses", c.poses},
                  {"bad_lines", c.bad_lines},   {"renormalized", c.renormalized},
                  {"stale_ticks", c.stale_ticks}, {"underruns", c.underruns}};
  }
  return j;
}

void print_summary(std::FILE* out, const RunSummary& s) {
  const FeedbackStats& f = s.feedback;
  const client::LatencyHistogram& l = f.latency();
  const double span = command_span_s(s.commands);
  std::fprintf(out, "kudaku-tool: tool %u, %s\n", s.tool_id, s.motion.c_str());
  std::fprintf(out, "  ended: %s\n", s.end_reason.c_str());
  std::fprintf(out,
               "  commands: %llu sent over %.2f s (%.0f Hz target), %llu disengaged, %llu write "
               "errors, %llu deadlines skipped\n",
               static_cast<unsigned long long>(s.commands.sent), span, s.rate_hz,
               static_cast<unsigned long long>(s.commands.disengaged),
               static_cast<unsigned long long>(s.commands.write_errors),
               static_cast<unsigned long long>(s.commands.skipped_deadlines));
  std::fprintf(out,
               "  feedback: %llu received at %.1f Hz, %llu ticks lost, %llu deadline misses, "
               "seq echo errors %llu, %llu not ours (rendered as zero)\n",
               static_cast<unsigned long long>(f.received()), f.rate_hz(),
               static_cast<unsigned long long>(f.ticks_lost()),
               static_cast<unsigned long long>(s.feedback_deadline_missed),
               static_cast<unsigned long long>(f.seq_echo_errors()),
               static_cast<unsigned long long>(f.not_ours()));
  std::fprintf(out, "  |force|: min %.3f N, max %.3f N, mean %.3f N; contact in %llu ticks (max %u masses)\n",
               f.force().min(), f.force().max(), f.force().mean(),
               static_cast<unsigned long long>(f.contact_ticks()), f.max_contacts());
  std::fprintf(out, "  latency (command -> feedback, %llu samples): p50 %.0f us, p99 %.0f us, max %.0f us\n",
               static_cast<unsigned long long>(l.count()), l.percentile_ns(50) * 1e-3,
               l.percentile_ns(99) * 1e-3, l.max_ns() * 1e-3);
  std::string flags;
  for (std::size_t i = 0; i < kFlagNames.size(); ++i) {
    if (f.flag_counts()[i] == 0) continue;
    if (!flags.empty()) flags += ", ";
    flags += std::string(kFlagNames[i].second) + " x" + std::to_string(f.flag_counts()[i]);
  }
  std::fprintf(out, "  flags: %s\n", flags.empty() ? "none" : flags.c_str());
  if (s.stdin_mode) {
    const StdinCounters& c = s.stdin_counters;
    std::fprintf(out,
                 "  stdin: %llu lines, %llu poses, %llu bad, %llu renormalized, %llu stale ticks, "
                 "%llu underruns\n",
                 static_cast<unsigned long long>(c.lines), static_cast<unsigned long long>(c.poses),
                 static_cast<unsigned long long>(c.bad_lines),
                 static_cast<unsigned long long>(c.renormalized),
                 static_cast<unsigned long long>(c.stale_ticks),
                 static_cast<unsigned long long>(c.underruns));
  }
  if (s.bodies.seen)
    std::fprintf(out, "  bodies touched: %llu springs yielded, %llu broken, %llu fragments\n",
                 static_cast<unsigned long long>(s.bodies.yielded),
                 static_cast<unsigned long long>(s.bodies.broken),
                 static_cast<unsigned long long>(s.bodies.fragments));
  if (s.hand.on) {
    const HandSummary& h = s.hand;
    std::fprintf(out,
                 "  hand (%s grip, %.0f g moving): energy delivered to the hand %.3f mJ (put in "
                 "%.3f mJ); peak |F| %.3f N; largest drop within 20 ms %.3f N (%.0f %%) at %.3f s\n",
                 h.grip.c_str(), h.moving_mass_kg * 1e3, h.energy_delivered_j * 1e3,
                 h.energy_in_j * 1e3, h.peak_force_n, h.largest_drop_n, 100 * h.largest_drop_share,
                 h.largest_drop_t_s);
    const PhaseLockSummary& k = h.lock;
    if (!k.on) {
      std::fprintf(out, "  device cycle: the free 1 ms clock (--no-phase-lock)\n");
    } else if (k.commands_locked == 0) {
      std::fprintf(out, "  device cycle: never locked to the server's ticks (no SimStatus?); the free clock\n");
    } else {
      std::fprintf(out,
                   "  device cycle: locked to the server's ticks after %.2f s (%s at the end); "
                   "%llu commands at the lead before their tick, %llu on the free clock; lead "
                   "%.0f us (%.0f..%.0f); %llu made their tick, %llu missed\n",
                   k.locked_after_s, k.locked_at_end ? "locked" : "not locked",
                   static_cast<unsigned long long>(k.commands_locked),
                   static_cast<unsigned long long>(k.commands_free), k.lead_us, k.lead_min_us,
                   k.lead_max_us, static_cast<unsigned long long>(k.made),
                   static_cast<unsigned long long>(k.missed));
    }
    auto line = [&](const char* what, const client::LatencyHistogram& l) {
      if (l.count() == 0) return;
      std::fprintf(out, "  pose to force, %s (%llu commands): p50 %.0f us, p99 %.0f us, max %.0f us\n",
                   what, static_cast<unsigned long long>(l.count()), l.percentile_ns(50) * 1e-3,
                   l.percentile_ns(99) * 1e-3, l.max_ns() * 1e-3);
    };
    line("locked", h.pose_to_force_locked);
    line("free clock", h.pose_to_force_free);
    if (h.applied_not_sent > 0)
      std::fprintf(out, "  %llu applied commands with a seq this client never sent\n",
                   static_cast<unsigned long long>(h.applied_not_sent));
  }
  if (!s.hand.csv.empty() || !s.hand.plot.empty() || !s.hand.force_depth_plot.empty()) {
    std::fprintf(out, "  trace: %llu ticks%s", static_cast<unsigned long long>(s.hand.trace_rows),
                 s.hand.trace_truncated ? " (truncated)" : "");
    if (!s.hand.csv.empty()) std::fprintf(out, ", CSV %s", s.hand.csv.c_str());
    if (!s.hand.plot.empty()) std::fprintf(out, ", plot %s", s.hand.plot.c_str());
    std::fprintf(out, "\n");
    if (!s.hand.force_depth_plot.empty())
      std::fprintf(out, "  force against depth: %s\n", s.hand.force_depth_plot.c_str());
  }
}

}  // namespace kudaku::tool
