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
  const auto us = [](int64_t ns) { return static_cast<double>(ns) * 1e-3; };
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
  j["latency_us"] = {{"samples", l.count()},       {"min", us(l.min_ns())},
                     {"p50", us(l.percentile_ns(50))}, {"p99", us(l.percentile_ns(99))},
                     {"max", us(l.max_ns())},        {"mean", l.mean_ns() * 1e-3}};
  j["flags"] = {{"counts", flags}, {"seen", seen}};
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
}

}  // namespace kudaku::tool
