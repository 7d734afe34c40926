// Summary statistics: running stats, the latency histogram's percentiles, the feedback
// bookkeeping (rate, lost ticks, contacts, flags, seq echo, latency once per applied seq) and JSON.
#include "tool/summary.hpp"

#include "kudaku_client/stats.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace kudaku::tool {
namespace {

using client::LatencyHistogram;
using client::RunningStats;

TEST(ClientStats, RunningStats) {
  RunningStats s;
  EXPECT_EQ(s.count(), 0u);
  EXPECT_EQ(s.min(), 0.0);
  EXPECT_EQ(s.mean(), 0.0);
  for (double v : {3.0, -1.0, 4.0}) s.add(v);
  EXPECT_EQ(s.count(), 3u);
  EXPECT_EQ(s.min(), -1.0);
  EXPECT_EQ(s.max(), 4.0);
  EXPECT_DOUBLE_EQ(s.mean(), 2.0);
}

TEST(ClientStats, PercentileSortedIsNearestRank) {
  std::vector<double> v;
  for (int i = 1; i <= 100; ++i) v.push_back(i);
  EXPECT_EQ(client::percentile_sorted(v, 50), 50);
  EXPECT_EQ(client::percentile_sorted(v, 99), 99);
  EXPECT_EQ(client::percentile_sorted(v, 100), 100);
  EXPECT_EQ(client::percentile_sorted(v, 0), 1);
  EXPECT_EQ(client::percentile_sorted({}, 50), 0);
}

TEST(ClientStats, LatencyHistogramPercentiles) {
  LatencyHistogram h(1000);
  EXPECT_EQ(h.percentile_ns(50), 0);
  // 1..100 us, exactly on bin edges + 500 ns.
  for (int i = 1; i <= 100; ++i) h.add(i * 1000 + 500);
  EXPECT_EQ(h.count(), 100u);
  EXPECT_EQ(h.percentile_ns(50), 51'000);  // 50th sample is 50.5 us: its bin's upper edge
  EXPECT_EQ(h.percentile_ns(99), 100'000);
  EXPECT_EQ(h.percentile_ns(100), 100'500);  // capped at the exact max
  EXPECT_EQ(h.max_ns(), 100'500);
  EXPECT_EQ(h.min_ns(), 1'500);
  EXPECT_DOUBLE_EQ(h.mean_ns(), 51'000.0);
}

TEST(ClientStats, LatencyHistogramOverflowAndNegative) {
  LatencyHistogram h(10);  // 0..10 us binned
  h.add(-5);               // clock skew: counts as 0
  h.add(5'000'000);        // 5 ms: overflow
  EXPECT_EQ(h.overflow(), 1u);
  EXPECT_EQ(h.percentile_ns(50), 1000);
  EXPECT_EQ(h.percentile_ns(99), 5'000'000);
  EXPECT_EQ(h.min_ns(), 0);
}

kudaku_ToolFeedback fb(uint64_t tick, uint64_t seq, int64_t client_ns, double fz, uint32_t contacts,
                       uint32_t flags = 0) {
  kudaku_ToolFeedback f{};
  f.tool_id = 3;
  f.tick = tick;
  f.applied_seq = seq;
  f.applied_client_time_ns = client_ns;
  f.force[2] = fz;
  f.force[0] = 0;
  f.contact_count = contacts;
  f.flags = flags;
  return f;
}

TEST(FeedbackStats, CountsRateTicksForceContactsFlags) {
  FeedbackStats s;
  // Receive at 1 ms spacing; tick 3 is missing.
  s.add(fb(1, 1, 0, 0.0, 0), 1'000'000, 1);
  s.add(fb(2, 2, 1'000'000, 1.0, 2, kudaku_TOOL_FLAG_CLAMPED), 2'000'000, 2);
  s.add(fb(4, 3, 2'000'000, 3.0, 5, kudaku_TOOL_FLAG_CLAMPED | kudaku_TOOL_FLAG_RATE_LIMITED),
        3'000'000, 3);
  EXPECT_EQ(s.received(), 3u);
  EXPECT_DOUBLE_EQ(s.rate_hz(), 1000.0);
  EXPECT_EQ(s.ticks_lost(), 1u);
  EXPECT_EQ(s.first_tick(), 1u);
  EXPECT_EQ(s.last_tick(), 4u);
  EXPECT_EQ(s.force().min(), 0.0);
  EXPECT_EQ(s.force().max(), 3.0);
  EXPECT_DOUBLE_EQ(s.force().mean(), 4.0 / 3.0);
  EXPECT_EQ(s.contact_ticks(), 2u);
  EXPECT_EQ(s.max_contacts(), 5u);
  EXPECT_EQ(s.flag_counts()[0], 2u);  // CLAMPED
  EXPECT_EQ(s.flag_counts()[4], 1u);  // RATE_LIMITED
  EXPECT_EQ(s.flags_seen(), kudaku_TOOL_FLAG_CLAMPED | kudaku_TOOL_FLAG_RATE_LIMITED);
  EXPECT_EQ(flag_string(s.flags_seen()), "CLAMPED|RATE_LIMITED");
  EXPECT_EQ(s.seq_echo_errors(), 0u);
}

TEST(FeedbackStats, LatencyOncePerAppliedSeq) {
  FeedbackStats s;
  // Command 1 sent at 10 us; feedback applying it received at 310 us, then again at 1310 us
  // (the client is slower than the server): only the first counts.
  s.add(fb(1, 1, 10'000, 0, 0), 310'000, 1);
  s.add(fb(2, 1, 10'000, 0, 0), 1'310'000, 1);
  s.add(fb(3, 2, 1'000'000, 0, 0), 1'500'000, 2);
  EXPECT_EQ(s.latency().count(), 2u);
  EXPECT_EQ(s.latency().max_ns(), 500'000);
  EXPECT_EQ(s.latency().min_ns(), 300'000);
  EXPECT_EQ(s.last_applied_seq(), 2u);
}

TEST(FeedbackStats, SeqEchoErrorsAndNoCommandYet) {
  FeedbackStats s;
  s.add(fb(1, 0, 0, 0, 0), 1, 0);      // nothing applied yet
  s.add(fb(2, 5, 0, 0, 0), 2, 5);
  s.add(fb(3, 4, 0, 0, 0), 3, 6);      // went backwards
  s.add(fb(4, 9, 0, 0, 0), 4, 6);      // a seq never sent
  EXPECT_EQ(s.no_command_yet(), 1u);
  EXPECT_EQ(s.seq_echo_errors(), 2u);
  EXPECT_EQ(s.last_applied_seq(), 5u);
}

TEST(FeedbackStats, TickRestartIsNotLoss) {
  FeedbackStats s;
  s.add(fb(100, 1, 0, 0, 0), 1, 1);
  s.add(fb(0, 2, 0, 0, 0), 2, 2);  // server reset
  s.add(fb(1, 3, 0, 0, 0), 3, 3);
  EXPECT_EQ(s.ticks_lost(), 0u);
  EXPECT_EQ(s.tick_restarts(), 1u);
}

TEST(Summary, FlagString) {
  EXPECT_EQ(flag_string(0), "");
  EXPECT_EQ(flag_string(kudaku_TOOL_FLAG_WATCHDOG | kudaku_TOOL_FLAG_DISENGAGED),
            "WATCHDOG|DISENGAGED");
  EXPECT_EQ(flag_string(0x10000), "0x10000");
  EXPECT_EQ(flag_string(kudaku_TOOL_FLAG_ENGAGING | kudaku_TOOL_FLAG_UNOWNED), "ENGAGING|UNOWNED");
}

TEST(Summary, JsonHasTheFigures) {
  RunSummary r;
  r.tool_id = 3;
  r.motion = "poke: ...";
  r.rate_hz = 1000;
  r.end_reason = "motion finished";
  r.commands.sent = 1001;
  r.commands.first_ns = 0;
  r.commands.last_ns = 1'000'000'000;
  r.commands.last_seq = 1001;
  r.feedback.add(fb(1, 1, 0, 2.0, 1, kudaku_TOOL_FLAG_WATCHDOG), 400'000, 1);
  r.feedback.add(fb(2, 2, 1'000'000, 4.0, 0), 1'500'000, 2);
  r.stdin_mode = true;
  r.stdin_counters.bad_lines = 2;
  const nlohmann::json j = summary_json(r);
  EXPECT_EQ(j["tool_id"], 3);
  EXPECT_EQ(j["commands"]["sent"], 1001);
  EXPECT_DOUBLE_EQ(j["commands"]["rate_hz"].get<double>(), 1000.0);
  EXPECT_EQ(j["feedback"]["received"], 2);
  EXPECT_DOUBLE_EQ(j["feedback"]["rate_hz"].get<double>(), 1e9 / 1'100'000);
  EXPECT_DOUBLE_EQ(j["force_N"]["max"].get<double>(), 4.0);
  EXPECT_DOUBLE_EQ(j["force_N"]["mean"].get<double>(), 3.0);
  EXPECT_EQ(j["contacts"]["ticks"], 1);
  EXPECT_EQ(j["latency_us"]["samples"], 2);
  EXPECT_DOUBLE_EQ(j["latency_us"]["max"].get<double>(), 500.0);
  EXPECT_EQ(j["flags"]["counts"]["WATCHDOG"], 1);
  EXPECT_EQ(j["flags"]["seen"], nlohmann::json::array({"WATCHDOG"}));
  EXPECT_EQ(j["stdin"]["bad_lines"], 2);
  EXPECT_EQ(j["end_reason"], "motion finished");
  // The human form prints without crashing.
  std::FILE* devnull = std::fopen("/dev/null", "w");
  print_summary(devnull, r);
  std::fclose(devnull);
}

}  // namespace
}  // namespace kudaku::tool
