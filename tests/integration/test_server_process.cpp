// The kudaku-server binary at 1 kHz over loopback (config/cyclonedds.xml) against a tool client in
// this test: feedback rate, and the live state hash against kudaku-sim --commands.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "dds/kudaku_dds.hpp"
#include "rt/periodic_clock.hpp"

namespace {

namespace kd = kudaku::dds;
constexpr dds_domainid_t kDomain = 80;

std::string xml() { return std::string(KUDAKU_SOURCE_DIR) + "/config/cyclonedds.xml"; }

pid_t spawn(const std::vector<std::string>& args) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

std::string run_capture(const std::string& cmd) {
  std::string out;
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[4096];
    std::size_t n;
    while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
    pclose(p);
  }
  return out;
}

TEST(ServerProcess, FeedbackEveryTickAndTheLiveHashMatchesTheOfflineRunner) {
  const std::string log = testing::TempDir() + "kudaku_commands_" + std::to_string(getpid()) + ".txt";
  const pid_t server = spawn({KUDAKU_SERVER_BIN, "--config", std::string(KUDAKU_SOURCE_DIR) + "/config/server.yaml",
                              "--domain", std::to_string(kDomain), "--dds-config", xml(),
                              "--log-commands", log, "--log-level", "warn"});
  ASSERT_GT(server, 0);

  kd::Domain domain(kDomain, kd::config_file_uri(xml()));
  kd::Participant participant(domain);
  kd::Topic<kudaku_ToolCommand> cmd_topic(participant);
  kd::Topic<kudaku_ToolFeedback> fb_topic(participant);
  kd::Topic<kudaku_SimStatus> status_topic(participant);
  kd::Writer<kudaku_ToolCommand> cmd(cmd_topic);
  // Deep histories, taken sample by sample: a receive thread that the loaded machine does not
  // schedule for a few milliseconds must not lose samples that did arrive (with keep-last 1 it
  // did, and the ratio below then measured this test, not the server: 0.91 was seen).
  kd::Reader<kudaku_ToolFeedback> fb(
      fb_topic, kd::Qos(kd::preset_qos(kd::QosPreset::kFeedback)).deadline(DDS_INFINITY).keep_last(10000), 1);
  kd::Reader<kudaku_SimStatus> status(status_topic, kd::Qos(kd::preset_qos(kd::QosPreset::kStream)).keep_last(10000), 1);
  ASSERT_TRUE(cmd.wait_for_readers(1, DDS_SECS(20)));
  ASSERT_TRUE(fb.wait_for_writers(1, DDS_SECS(20)));
  ASSERT_TRUE(status.wait_for_writers(1, DDS_SECS(20)));

  // Receive feedback and status in their own thread, waking on data.
  std::atomic<bool> stop{false};
  std::set<std::uint64_t> fb_ticks;
  std::map<std::uint64_t, std::uint64_t> hashes;
  double max_force = 0;
  std::thread receiver([&] {
    kudaku_ToolFeedback fbuf[256];
    kudaku_SimStatus sbuf[256];
    void* ptrs[256];
    dds_sample_info_t infos[256];
    while (!stop.load()) {
      fb.wait(DDS_MSECS(50));
      for (dds_return_t n = 256; n == 256;) {
        for (int i = 0; i < 256; ++i) ptrs[i] = &fbuf[i];
        n = dds_take(fb.handle(), ptrs, infos, 256, 256);
        for (dds_return_t i = 0; i < n; ++i) {
          if (!infos[i].valid_data) continue;
          fb_ticks.insert(fbuf[i].tick);
          max_force = std::max(max_force, std::abs(fbuf[i].force[2]));
        }
      }
      for (dds_return_t n = 256; n == 256;) {
        for (int i = 0; i < 256; ++i) ptrs[i] = &sbuf[i];
        n = dds_take(status.handle(), ptrs, infos, 256, 256);
        for (dds_return_t i = 0; i < n; ++i)
          if (infos[i].valid_data) hashes[sbuf[i].tick] = sbuf[i].state_hash;
      }
    }
  });

  // A 1 kHz client: a slow approach down 1 cm, 5 mm into the block, then back up. Its first
  // command claims the tool; the force ramps in (docs/safety.md).
  kudaku_ToolCommand c{};
  c.tool_id = 1;
  c.orientation[0] = 1;
  c.engaged = true;
  kudaku::rt::PeriodicClock clock(1'000'000);
  clock.start_now();
  const int kTicks = 5000;
  for (int k = 0; k < kTicks; ++k) {
    clock.wait();
    const double t = k * 1e-3;
    const double depth = 0.008 * std::sin(3.14159265 * t / 5.0);  // 5 mm into the block at most
    c.seq = static_cast<std::uint64_t>(k + 1);
    c.client_time_ns = kudaku::rt::monotonic_ns();
    c.position[0] = 0.0021;
    c.position[1] = -0.0013;
    c.position[2] = 0.062 - depth;
    cmd.write(c);
  }
  kill(server, SIGTERM);
  int st = 0;
  waitpid(server, &st, 0);
  stop.store(true);
  receiver.join();
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << st;

  // >= 99% of the ticks over the 5 s have feedback (best-effort, loopback).
  ASSERT_FALSE(fb_ticks.empty());
  const std::uint64_t first = *fb_ticks.begin(), last = *fb_ticks.rbegin();
  const double ratio = static_cast<double>(fb_ticks.size()) / static_cast<double>(last - first + 1);
  std::printf("feedback: %zu of %llu ticks (%.2f%%), max |Fz| %.3f N\n", fb_ticks.size(),
              static_cast<unsigned long long>(last - first + 1), 100 * ratio, max_force);
  EXPECT_GE(last - first + 1, 4500u);
  EXPECT_GE(ratio, 0.99);
  EXPECT_GT(max_force, 0.0);

  // The offline runner, fed the server's per-tick commands, reaches the same hash at a tick the
  // server published late in the run.
  ASSERT_GT(hashes.size(), 100u);
  auto it = hashes.lower_bound(last - 200);
  ASSERT_NE(it, hashes.end());
  const std::uint64_t tick = it->first;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(it->second));
  std::ostringstream cmdline;
  cmdline << KUDAKU_SIM_BIN << " " << KUDAKU_SOURCE_DIR << "/config/scenes/poke.yaml --commands "
          << log << " --duration " << tick * 1e-3 << " -q --json - 2>&1";
  const std::string out = run_capture(cmdline.str());
  EXPECT_NE(out.find(std::string("\"state_hash\": \"") + hex + "\""), std::string::npos)
      << "tick " << tick << " live hash " << hex << "\n" << out.substr(0, 2000);
  std::remove(log.c_str());
}

}  // namespace
