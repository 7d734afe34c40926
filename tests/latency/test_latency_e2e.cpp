// kudaku-latency against the real kudaku-server over config/cyclonedds.xml, in both modes: the
// JSON has its fields, the figures are consistent with each other and with the server's own tick
// count, every latency is >= 0, and the median is far below a generous bound. Nothing here
// compares the modes or depends on the machine being quiet (docs/latency.md has the figures).
// Domain ids 40-49.
#include "test_files.hpp"
#include "child_process.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <fstream>
#include <regex>
#include <sstream>
#include <string>

namespace {

using kudaku::test::slurp;

using kudaku::test::Child;
using nlohmann::json;

std::string xml() { return std::string(KUDAKU_SOURCE_DIR) + "/config/cyclonedds.xml"; }
std::string tmp(const std::string& name) {
  return testing::TempDir() + "kudaku_latency_" + std::to_string(getpid()) + "_" + name;
}

// The server's own tick count from its exit summary ("kudaku-server: N ticks ...").
long server_ticks(const std::string& text) {
  std::smatch m;
  if (std::regex_search(text, m, std::regex("kudaku-server: ([0-9]+) ticks"))) return std::stol(m[1]);
  return -1;
}

void expect_distribution(const json& d, const std::string& name) {
  for (const char* k : {"count", "min", "mean", "p50", "p90", "p99", "p99_9", "max"})
    ASSERT_TRUE(d.contains(k)) << name << "." << k;
  EXPECT_LE(d["min"].get<double>(), d["p50"].get<double>()) << name;
  EXPECT_LE(d["p50"].get<double>(), d["p90"].get<double>()) << name;
  EXPECT_LE(d["p90"].get<double>(), d["p99"].get<double>()) << name;
  EXPECT_LE(d["p99"].get<double>(), d["p99_9"].get<double>()) << name;
  EXPECT_LE(d["p99_9"].get<double>(), d["max"].get<double>()) << name;
}

void run_mode(const std::string& mode, int domain) {
  const std::string srv_out = tmp(mode + "_server.txt");
  const std::string json_path = tmp(mode + ".json");
  const std::string png = tmp(mode);
  const std::string lat_out = tmp(mode + "_client.txt");
  Child server({KUDAKU_SERVER_BIN, "--config", std::string(KUDAKU_SOURCE_DIR) + "/config/server.yaml",
                "--domain", std::to_string(domain), "--dds-config", xml(), "--log-level", "warn"},
               srv_out);
  Child client({KUDAKU_LATENCY_BIN, "--domain", std::to_string(domain), "--dds-config", xml(),
                "--mode", mode, "--duration", "3", "--warmup", "1", "--wait-server", "20",
                "--json", json_path, "--png-prefix", png},
               lat_out);
  const int rc = client.wait(60);
  server.stop();
  ASSERT_EQ(rc, 0) << slurp(lat_out);

  const json j = json::parse(slurp(json_path));
  EXPECT_EQ(j["mode"], mode);
  EXPECT_EQ(j["period_ns"], 1'000'000);
  EXPECT_GT(j["duration_s"].get<double>(), 2.9);
  EXPECT_GE(j["warmup_s"].get<double>(), 1.0);
  for (const char* k : {"latency_us", "wait_us", "service_us", "one_way_us", "interarrival_us",
                        "jitter_us"})
    expect_distribution(j[k], k);
  expect_distribution(j["server"]["wake_lateness_us"], "wake_lateness_us");
  expect_distribution(j["server"]["step_compute_us"], "step_compute_us");

  // Latency: counted, never negative (one host clock), and the median far below 5 ms.
  const json& lat = j["latency_us"];
  EXPECT_GT(lat["count"].get<uint64_t>(), 1000u);
  EXPECT_GE(lat["min"].get<double>(), 0.0);
  EXPECT_EQ(j["negative_latency"], 0);
  EXPECT_LT(lat["p50"].get<double>(), 5000.0);
  EXPECT_GE(j["one_way_us"]["min"].get<double>(), 0.0);

  // Feedback: received + lost spans exactly the ticks seen, and the server stepped at least as
  // many ticks as the client accounts for. "Lost" includes samples the client's keep-last-1
  // reader overwrote while its thread was not scheduled, which on a loaded 2-core machine is
  // not rare (9 % was seen): the bound only catches a stream that is mostly missing. The real
  // figures are in docs/latency.md, measured with the machine lock held.
  const json& fb = j["feedback"];
  const auto received = fb["received"].get<uint64_t>();
  const auto lost = fb["lost"].get<uint64_t>();
  ASSERT_GT(received, 2000u);
  EXPECT_EQ(fb["restarts"], 0);
  EXPECT_EQ(received + lost, fb["last_tick"].get<uint64_t>() - fb["first_tick"].get<uint64_t>() + 1);
  EXPECT_LE(lost, received);
  const long ticks = server_ticks(slurp(srv_out));
  ASSERT_GT(ticks, 0) << slurp(srv_out);
  EXPECT_LE(fb["last_tick"].get<uint64_t>(), static_cast<uint64_t>(ticks));
  EXPECT_LE(fb["late"].get<uint64_t>(), received);

  // Commands: each applied one was sent; superseded and unknown ones were sent and not applied.
  const json& c = j["commands"];
  const auto sent = c["sent"].get<uint64_t>();
  const auto applied = c["applied"].get<uint64_t>();
  EXPECT_GT(sent, 2000u);
  EXPECT_GT(applied, 0u);
  // Every applied command of the measurement has a latency, except warm-up commands applied
  // just after it began (one or two).
  EXPECT_LE(lat["count"].get<uint64_t>(), applied);
  EXPECT_LE(applied, lat["count"].get<uint64_t>() + 2);
  EXPECT_LE(applied + c["superseded"].get<uint64_t>() + c["unknown_across_lost_feedback"].get<uint64_t>(),
            sent + 2);
  EXPECT_EQ(c["write_errors"], 0);
  EXPECT_GE(c["first_seq"].get<uint64_t>(), 1u);

  // The DDS statuses and the server's stream.
  EXPECT_DOUBLE_EQ(j["deadline_missed"]["feedback_deadline_ms"].get<double>(), 5.0);
  EXPECT_TRUE(j["deadline_missed"]["feedback_reader"].is_number_unsigned());
  EXPECT_TRUE(j["deadline_missed"]["command_writer_offered"].is_number_unsigned());
  const json& s = j["server"];
  EXPECT_GT(s["status_received"].get<uint64_t>(), 2000u);
  EXPECT_GT(s["step_compute_us"]["p50"].get<double>(), 0.0);
  EXPECT_GE(s["wake_lateness_us"]["min"].get<double>(), 0.0);
  EXPECT_EQ(s["rejected_commands"], 0);
  EXPECT_EQ(fb["not_ours"], 0);  // the only device: every measured feedback names our writer
  EXPECT_LE(s["overruns"].get<uint64_t>(), s["overruns_total"].get<uint64_t>());

  // The grid is learned in both modes; only locked mode sends by it.
  EXPECT_TRUE(j["phase_lock"]["locked"].get<bool>());
  EXPECT_NEAR(j["phase_lock"]["period_ns"].get<double>(), 1e6, 1000.0);
  if (mode == "locked") {
    // The adaptive lead stays within its clamps, and the lock judged commands at their ticks.
    const json& lead = j["lead"];
    EXPECT_TRUE(lead["adaptive"].get<bool>());
    EXPECT_GE(lead["min_us"].get<double>(), 20.0);
    EXPECT_LE(lead["max_us"].get<double>(), 500.0);
    EXPECT_LE(lead["min_us"].get<double>(), j["lead_us"].get<double>());
    EXPECT_GE(lead["max_us"].get<double>(), j["lead_us"].get<double>());
    EXPECT_GT(lead["made"].get<uint64_t>() + lead["missed"].get<uint64_t>(), 1000u);
    EXPECT_LE(lead["made"].get<uint64_t>() + lead["missed"].get<uint64_t>(), sent + 2);
    EXPECT_TRUE(c["missed_tick"].is_number_unsigned());
  } else {
    EXPECT_TRUE(j["lead_us"].is_null());
    EXPECT_TRUE(j["lead"].is_null());
  }

  for (const char* suffix : {"_histogram.png", "_timeline.png"}) {
    const std::string p = slurp(png + suffix);
    ASSERT_GT(p.size(), 1000u) << suffix;
    EXPECT_EQ(p.substr(1, 3), "PNG") << suffix;
  }
}

TEST(LatencyE2e, FreeModeAgainstTheServer) { run_mode("free", 40); }

TEST(LatencyE2e, LockedModeAgainstTheServer) { run_mode("locked", 41); }

TEST(LatencyE2e, ASecondRunIsANewSessionFromSeqOne) {
  // Two clients one after the other against one server: the second is a new writer, so a new
  // session of the tool; its seq starts at 1 again and is not rejected.
  const std::string srv_out = tmp("seq_server.txt");
  Child server({KUDAKU_SERVER_BIN, "--config", std::string(KUDAKU_SOURCE_DIR) + "/config/server.yaml",
                "--domain", "42", "--dds-config", xml(), "--log-level", "warn"},
               srv_out);
  uint64_t first_seq[2] = {0, 0};
  for (int run = 0; run < 2; ++run) {
    const std::string json_path = tmp("seq" + std::to_string(run) + ".json");
    const std::string out = tmp("seq" + std::to_string(run) + ".txt");
    Child client({KUDAKU_LATENCY_BIN, "--domain", "42", "--dds-config", xml(), "--duration", "1",
                  "--warmup", "0.5", "--wait-server", "20", "--json", json_path, "-q"},
                 out);
    ASSERT_EQ(client.wait(60), 0) << slurp(out);
    const json j = json::parse(slurp(json_path));
    first_seq[run] = j["commands"]["first_seq"].get<uint64_t>();
    EXPECT_GT(j["commands"]["applied"].get<uint64_t>(), 0u) << run;
    EXPECT_EQ(j["server"]["rejected_commands"], 0) << run;
  }
  server.stop();
  EXPECT_EQ(first_seq[0], 1u);
  EXPECT_EQ(first_seq[1], 1u);
}

TEST(LatencyE2e, NoServerIsExitCode3) {
  const std::string out = tmp("noserver.txt");
  Child client({KUDAKU_LATENCY_BIN, "--domain", "43", "--dds-config", xml(), "--duration", "1",
                "--wait-server", "1"},
               out);
  EXPECT_EQ(client.wait(30), 3) << slurp(out);
}

}  // namespace
