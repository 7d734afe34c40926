// kudaku-tool end to end over loopback DDS against the fake server (fake_server.hpp): the tool
// sends the motion, the feedback echoes its seq, latency is measured, the summary and its JSON
// are right, stdin lines are parsed and bad ones reported, the dead-man switch and Ctrl-C end in
// disengaged commands. In process (run_tool) and as the real program (kudaku-tool, spawned).
// Waits are on conditions with generous timeouts; nothing passes or fails on timing.
#include "test_files.hpp"
#include "fake_server.hpp"
#include "fixture.hpp"

#include "kudaku_client/signals.hpp"
#include "tool/motion.hpp"
#include "tool/pose_source.hpp"
#include "tool/tool_client.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace kudaku::client::test {
namespace {

using kudaku::test::slurp;

namespace kd = kudaku::dds;
using tool::ToolOptions;

// Polls `cond` every 10 ms up to `timeout_s`: for conditions on another thread or process
// that offer nothing to wait on. Returns whether it held.
template <typename F>
bool eventually(F cond, double timeout_s = 30) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!cond()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

struct InProcess {
  explicit InProcess(TestDomain d)
      : domain(id(d), kd::loopback_config()), server_participant(domain), tool_participant(domain) {}
  kd::Domain domain;
  kd::Participant server_participant;
  kd::Participant tool_participant;
};

void expect_strictly_increasing_seq(const std::vector<kudaku_ToolCommand>& cmds) {
  for (std::size_t i = 1; i < cmds.size(); ++i)
    ASSERT_GT(cmds[i].seq, cmds[i - 1].seq) << "at " << i;
}

TEST(ToolEndToEnd, PokeInProcess) {
  reset_stop();
  InProcess dds(TestDomain::kPokeInProcess);
  FakeServerOptions fo;
  fo.stiffness = 500;
  FakeServer server(dds.server_participant, fo);

  tool::PokeParams p;
  p.start = {0, 0, 0.01};
  p.target = {0, 0, 0};
  p.depth = 0.004;
  p.speed = 0.05;
  p.dwell = 0.1;
  p.pause = 0.1;
  p.repeat = 2;
  tool::MotionSource source(tool::make_poke(p));
  ToolOptions o;
  o.tool_id = 5;
  o.wait_server_s = 20;
  o.drain_s = 0.5;
  const tool::RunSummary s = tool::run_tool(dds.tool_participant, o, source);

  EXPECT_EQ(s.end_reason, "motion finished");
  EXPECT_FALSE(s.interrupted);
  EXPECT_GT(s.commands.sent, 10u);
  EXPECT_EQ(s.commands.write_errors, 0u);
  EXPECT_EQ(s.commands.last_seq, s.commands.sent);
  EXPECT_EQ(s.commands.disengaged, 1u);  // the final command

  const std::vector<kudaku_ToolCommand> cmds = server.commands();
  ASSERT_FALSE(cmds.empty());
  expect_strictly_increasing_seq(cmds);
  double zmin = 1, zmax = -1;
  for (const kudaku_ToolCommand& c : cmds) {
    EXPECT_EQ(c.tool_id, 5u);
    EXPECT_EQ(c.position[0], 0.0);
    EXPECT_EQ(c.position[1], 0.0);
    EXPECT_EQ(c.orientation[0], 1.0);
    EXPECT_GT(c.client_time_ns, 0);
    zmin = std::min(zmin, c.position[2]);
    zmax = std::max(zmax, c.position[2]);
  }
  EXPECT_NEAR(zmin, -0.004, 1e-9);  // the dwell at the bottom makes sure it was taken
  EXPECT_LE(zmax, 0.01 + 1e-12);
  // The final command: disengaged, the last seq, back at the start. Local delivery is direct.
  EXPECT_FALSE(cmds.back().engaged);
  EXPECT_EQ(cmds.back().seq, s.commands.last_seq);
  EXPECT_NEAR(cmds.back().position[2], 0.01, 1e-9);

  const tool::FeedbackStats& f = s.feedback;
  EXPECT_GT(f.received(), 10u);
  EXPECT_EQ(f.seq_echo_errors(), 0u);
  EXPECT_LE(f.last_applied_seq(), s.commands.last_seq);
  EXPECT_GT(f.last_applied_seq(), 0u);
  EXPECT_NEAR(f.force().max(), 500 * 0.004, 1e-9);
  EXPECT_EQ(f.force().min(), 0.0);
  EXPECT_GT(f.contact_ticks(), 0u);
  EXPECT_EQ(f.max_contacts(), 1u);
  EXPECT_GT(f.latency().count(), 0u);
  EXPECT_GT(f.latency().percentile_ns(50), 0);
  EXPECT_GT(f.rate_hz(), 0.0);
  EXPECT_GT(f.flag_counts()[3], 0u) << "the final disengaged command's feedback";

  const nlohmann::json j = tool::summary_json(s);
  EXPECT_EQ(j["commands"]["sent"], s.commands.sent);
  EXPECT_EQ(j["feedback"]["received"], f.received());
  EXPECT_DOUBLE_EQ(j["force_N"]["max"].get<double>(), f.force().max());
}

// --hand: the closed loop over DDS. The fake server's wall (500 N/m at z = 0) pushes the
// simulated handle back: the stiff grip (800 N/m) aiming 4 mm into it settles about 2.5 mm in,
// at about 1.2 N. Domain 190 (docs/haptics.md's tests use 190..199).
TEST(ToolEndToEnd, HandModelIsHeldBackByTheRenderedForce) {
  reset_stop();
  kd::Domain domain(190, kd::loopback_config());
  kd::Participant server_participant(domain), tool_participant(domain);
  FakeServer server(server_participant);
  tool::PokeParams p;
  p.start = {0, 0, 0.01};
  p.target = {0, 0, 0};
  p.depth = 0.004;
  p.speed = 0.02;
  p.dwell = 0.5;
  p.repeat = 1;
  tool::MotionSource source(tool::make_poke(p));
  ToolOptions o;
  o.tool_id = 5;
  o.wait_server_s = 20;
  o.drain_s = 0.2;
  o.watch_bodies = false;
  kudaku::hand::HandParams hp;
  hp.grip = *kudaku::hand::builtin_grip("stiff");
  hp.device_mass_kg = *kudaku::hand::device_mass_kg("touch");
  o.hand = hp;
  const std::string csv = ::testing::TempDir() + "kudaku_hand_trace.csv";
  o.trace_csv = csv;
  const tool::RunSummary s = tool::run_tool(tool_participant, o, source);

  ASSERT_TRUE(s.hand.on);
  EXPECT_EQ(s.hand.grip, "stiff");
  // The fake server publishes no SimStatus: the phase lock (on by default) never locks, and the
  // device cycle stays on the free clock; every command applied is one the tool sent.
  EXPECT_TRUE(s.hand.lock.on);
  EXPECT_EQ(s.hand.lock.commands_locked, 0u);
  EXPECT_EQ(s.hand.lock.locked_after_s, -1.0);
  EXPECT_EQ(s.hand.lock.commands_free + 1, s.commands.sent);
  EXPECT_GT(s.hand.applied, 0u);
  EXPECT_EQ(s.hand.applied_not_sent, 0u);
  EXPECT_EQ(s.hand.pose_to_force_free.count(), s.hand.applied);
  EXPECT_EQ(s.hand.csv, csv);
  // One row per tick: the engaged commands and the last tick, whose pose the final disengaged
  // command carries.
  EXPECT_EQ(s.hand.trace_rows, s.commands.sent);
  EXPECT_GT(s.hand.peak_force_n, 0.5);
  EXPECT_LT(s.hand.peak_force_n, 3.0);
  EXPECT_TRUE(std::isfinite(s.hand.energy_delivered_j));
  // Over the dwell (the aim at -4 mm for 0.5 s) the wall holds the handle above the aim: about
  // 1.5 mm at equilibrium (800 N/m grip against the 500 N/m wall). How much of the wall's force
  // the driver renders depends on how timely the feedback is (a loaded machine delays some past
  // the driver's 5 ms hold), so the check is the balance, not a height: at rest the grip's spring
  // carries the rendered force, mean(z - ref_z) = mean(F_z) / 800 N/m (the grip's damping and the
  // handle's inertia add some 0.02 mm over the 0.5 s), and the force is there.
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);  // header
  std::size_t lines = 1, dwell = 0;
  double above = 0, fz = 0;
  while (std::getline(in, line)) {
    ++lines;
    std::vector<double> v;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) v.push_back(std::stod(cell));
    ASSERT_GE(v.size(), 13u);
    if (std::abs(v[3] + 0.004) < 1e-9) {  // ref_z at the bottom
      above += v[6] - v[3];              // z - ref_z
      fz += v[12];                       // the rendered F_z
      ++dwell;
    }
  }
  EXPECT_EQ(lines, s.hand.trace_rows + 1);  // the header
  ASSERT_GT(dwell, 100u);
  above /= static_cast<double>(dwell);
  fz /= static_cast<double>(dwell);
  EXPECT_GT(fz, 0.2);
  EXPECT_GT(above, 0.0);
  EXPECT_NEAR(above, fz / 800.0, 0.2e-3) << "mean F_z " << fz << " N";
  std::remove(csv.c_str());
}

TEST(ToolEndToEnd, HandModelNeedsAScriptedMotion) {
  reset_stop();
  kd::Domain domain(191, kd::loopback_config());
  kd::Participant participant(domain);
  tool::StdinOptions so;
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  tool::StdinSource source(fds[0], so);
  ToolOptions o;
  o.tool_id = 5;
  o.wait_server_s = 0;
  o.hand = kudaku::hand::HandParams{.device_mass_kg = 0.045, .grip = *kudaku::hand::builtin_grip("relaxed")};
  EXPECT_THROW(tool::run_tool(participant, o, source), std::invalid_argument);
  close(fds[1]);
  source.stop();
  close(fds[0]);
}

TEST(ToolEndToEnd, StdinLinesInProcess) {
  reset_stop();
  InProcess dds(TestDomain::kStdinInProcess);
  FakeServer server(dds.server_participant);

  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  std::mutex reports_mutex;
  std::vector<std::string> reports;
  tool::StdinOptions so;
  so.pacing = tool::StdinOptions::Pacing::kPaced;
  so.stale_after_ns = 0;
  so.report = [&](const std::string& m) {
    std::lock_guard lock(reports_mutex);
    reports.push_back(m);
  };
  tool::StdinSource source(fds[0], so);
  const std::string input =
      "0 0 0.01\n"
      "this is not a pose\n"
      "0 0 -0.002\n"
      "# a comment\n"
      "0,0,-0.003, 0,0,0,2, 1\n"
      "0 0 0 0 0 0 0\n";
  ASSERT_EQ(write(fds[1], input.data(), input.size()), static_cast<ssize_t>(input.size()));
  close(fds[1]);

  ToolOptions o;
  o.tool_id = 9;
  o.rate_hz = 200;
  o.wait_server_s = 20;
  const tool::RunSummary s = tool::run_tool(dds.tool_participant, o, source);
  close(fds[0]);

  EXPECT_EQ(s.end_reason, "end of input");
  EXPECT_TRUE(s.stdin_mode);
  EXPECT_EQ(s.stdin_counters.lines, 6u);
  EXPECT_EQ(s.stdin_counters.poses, 3u);
  EXPECT_EQ(s.stdin_counters.bad_lines, 2u);
  EXPECT_EQ(s.stdin_counters.renormalized, 1u);
  EXPECT_EQ(s.commands.sent, 4u);  // three poses, one per tick, then the final disengaged one
  {
    std::lock_guard lock(reports_mutex);
    ASSERT_EQ(reports.size(), 2u);
    EXPECT_EQ(reports[0].rfind("stdin:2: ", 0), 0u) << reports[0];
    EXPECT_EQ(reports[1].rfind("stdin:6: ", 0), 0u) << reports[1];
    EXPECT_NE(reports[1].find("zero quaternion"), std::string::npos) << reports[1];
  }
  ASSERT_TRUE(eventually([&] { return !server.commands().empty() && !server.commands().back().engaged; }));
  const std::vector<kudaku_ToolCommand> cmds = server.commands();
  expect_strictly_increasing_seq(cmds);
  const std::set<double> zs{0.01, -0.002, -0.003};
  for (const kudaku_ToolCommand& c : cmds) EXPECT_EQ(zs.count(c.position[2]), 1u) << c.position[2];
  // The quaternion line: normalized (0, 0, 0, 2) -> (0, 0, 0, 1); the final command keeps it.
  EXPECT_EQ(cmds.back().orientation[3], 1.0);
  EXPECT_EQ(cmds.back().position[2], -0.003);
}

TEST(ToolEndToEnd, DisengageAfterReleasesTheDeadMan) {
  reset_stop();
  InProcess dds(TestDomain::kDisengage);
  FakeServer server(dds.server_participant);
  tool::HoldParams h;
  h.position = {0, 0, -0.002};  // inside the wall: 1 N while engaged
  tool::MotionSource source(tool::make_hold(h));
  ToolOptions o;
  o.tool_id = 1;
  o.wait_server_s = 20;
  o.duration_s = 0.8;
  o.disengage_after_s = 0.3;
  o.drain_s = 0.3;
  const tool::RunSummary s = tool::run_tool(dds.tool_participant, o, source);
  EXPECT_EQ(s.end_reason, "duration reached");
  EXPECT_GT(s.commands.disengaged, 1u);
  EXPECT_LT(s.commands.disengaged, s.commands.sent);
  const std::vector<kudaku_ToolCommand> cmds = server.commands();
  ASSERT_FALSE(cmds.empty());
  // Engaged first, then disengaged for good.
  const auto first_off = std::find_if(cmds.begin(), cmds.end(),
                                      [](const kudaku_ToolCommand& c) { return !c.engaged; });
  ASSERT_NE(first_off, cmds.end());
  EXPECT_TRUE(std::all_of(first_off, cmds.end(), [](const auto& c) { return !c.engaged; }));
  EXPECT_TRUE(cmds.front().engaged);
  EXPECT_NEAR(s.feedback.force().max(), 1.0, 1e-9);
  EXPECT_EQ(s.feedback.force().min(), 0.0);
  EXPECT_GT(s.feedback.flag_counts()[3], 0u);  // DISENGAGED
}

TEST(ToolEndToEnd, NoServerIsAClearError) {
  reset_stop();
  kd::Domain domain(id(TestDomain::kNoServer), kd::loopback_config());
  kd::Participant participant(domain);
  tool::MotionSource source(tool::make_hold({}));
  ToolOptions o;
  o.wait_server_s = 0.3;
  try {
    tool::run_tool(participant, o, source);
    FAIL() << "expected NoServerError";
  } catch (const tool::NoServerError& e) {
    const std::string domain = "domain " + std::to_string(id(TestDomain::kNoServer));
    EXPECT_NE(std::string(e.what()).find(domain), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no kudaku-server"), std::string::npos) << e.what();
  }
}

// ---- The program -------------------------------------------------------------------------------

class Child {
 public:
  /// Spawns `args` with stdin from `stdin_fd` (-1: /dev/null) and stderr into `stderr_path`.
  Child(std::vector<std::string> args, int stdin_fd, const std::string& stderr_path) {
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    if (stdin_fd >= 0)
      posix_spawn_file_actions_adddup2(&fa, stdin_fd, 0);
    else
      posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 2, stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
    rc_ = posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Child() {
    if (rc_ == 0 && !status_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  bool started() const { return rc_ == 0; }
  void signal(int sig) { ::kill(pid_, sig); }
  std::optional<int> wait_exit(double timeout_s = 60) {
    eventually(
        [&] {
          int st = 0;
          if (::waitpid(pid_, &st, WNOHANG) == pid_)
            status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
          return status_.has_value();
        },
        timeout_s);
    return status_;
  }

 private:
  pid_t pid_ = 0;
  int rc_ = -1;
  std::optional<int> status_;
};

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "kudaku_tool_" + name + "_" + std::to_string(getpid());
}


struct ProgramFixture {
  explicit ProgramFixture(TestDomain d)
      : domain_id(id(d)),
        domain(domain_id, kd::config_file_uri(KUDAKU_CYCLONEDDS_XML)),
        participant(domain),
        server(participant) {}
  std::vector<std::string> base_args(const std::string& json) const {
    return {KUDAKU_TOOL_BIN, "--domain", std::to_string(domain_id), "--dds-config",
            KUDAKU_CYCLONEDDS_XML, "--wait-server", "30", "--json", json, "--quiet"};
  }
  dds_domainid_t domain_id;
  kd::Domain domain;
  kd::Participant participant;
  FakeServer server;
};

TEST(ToolProgram, PokeWritesTheJsonSummary) {
  ProgramFixture fx(TestDomain::kProgramJson);
  const std::string json = temp_path("poke.json"), err = temp_path("poke.err");
  std::vector<std::string> args = fx.base_args(json);
  for (const char* a : {"--tool-id", "2", "poke", "--start", "0", "0", "0.01", "--target", "0",
                        "0", "0", "--depth", "0.003", "--speed", "0.05", "--dwell", "0.1",
                        "--repeat", "1"})
    args.emplace_back(a);
  Child child(args, -1, err);
  ASSERT_TRUE(child.started());
  const std::optional<int> rc = child.wait_exit();
  ASSERT_TRUE(rc.has_value()) << "kudaku-tool did not exit";
  ASSERT_EQ(*rc, 0) << slurp(err);

  const nlohmann::json j = nlohmann::json::parse(slurp(json));
  EXPECT_EQ(j["tool_id"], 2);
  EXPECT_EQ(j["end_reason"], "motion finished");
  EXPECT_EQ(j["interrupted"], false);
  const uint64_t sent = j["commands"]["sent"];
  EXPECT_GT(sent, 10u);
  EXPECT_EQ(j["commands"]["last_seq"], sent);
  EXPECT_GT(j["feedback"]["received"].get<uint64_t>(), 10u);
  EXPECT_EQ(j["feedback"]["seq_echo_errors"], 0);
  EXPECT_GT(j["feedback"]["last_applied_seq"].get<uint64_t>(), 0u);
  EXPECT_LE(j["feedback"]["last_applied_seq"].get<uint64_t>(), sent);
  EXPECT_NEAR(j["force_N"]["max"].get<double>(), 500 * 0.003, 1e-9);
  EXPECT_GT(j["contacts"]["ticks"].get<uint64_t>(), 0u);
  EXPECT_GT(j["latency_us"]["samples"].get<uint64_t>(), 0u);
  EXPECT_GT(j["latency_us"]["p50"].get<double>(), 0.0);
  EXPECT_GE(j["latency_us"]["p99"].get<double>(), j["latency_us"]["p50"].get<double>());
  EXPECT_GE(j["latency_us"]["max"].get<double>(), j["latency_us"]["p99"].get<double>());

  // What the fake server took: tool 2, increasing seq, the poke's line, its depth.
  ASSERT_TRUE(eventually([&] {
    const auto c = fx.server.commands();
    return !c.empty() && !c.back().engaged;
  })) << "no final disengaged command";
  const std::vector<kudaku_ToolCommand> cmds = fx.server.commands();
  expect_strictly_increasing_seq(cmds);
  double zmin = 1;
  for (const auto& c : cmds) {
    EXPECT_EQ(c.tool_id, 2u);
    zmin = std::min(zmin, c.position[2]);
  }
  EXPECT_NEAR(zmin, -0.003, 1e-9);
  EXPECT_LE(cmds.back().seq, sent);
}

TEST(ToolProgram, StdinPipeReportsBadLinesAndFinishes) {
  ProgramFixture fx(TestDomain::kProgramStdin);
  const std::string json = temp_path("stdin.json"), err = temp_path("stdin.err");
  int fds[2];
  ASSERT_EQ(pipe2(fds, O_CLOEXEC), 0);  // else the child holds the write end and never sees EOF
  std::vector<std::string> args = fx.base_args(json);
  for (const char* a : {"--tool-id", "4", "--rate", "100", "--motion", "stdin", "--pacing",
                        "paced", "--stale-after", "0"})
    args.emplace_back(a);
  Child child(args, fds[0], err);
  close(fds[0]);
  ASSERT_TRUE(child.started());
  const std::string input = "0.001 0.002 -0.001\n1 2\n0.001, 0.002, -0.002, 1, 0, 0, 0, on\n";
  ASSERT_EQ(write(fds[1], input.data(), input.size()), static_cast<ssize_t>(input.size()));
  close(fds[1]);
  const std::optional<int> rc = child.wait_exit();
  ASSERT_TRUE(rc.has_value());
  const std::string stderr_text = slurp(err);
  ASSERT_EQ(*rc, 0) << stderr_text;
  EXPECT_NE(stderr_text.find("stdin:2: expected 3, 4, 7 or 8 fields"), std::string::npos)
      << stderr_text;
  const nlohmann::json j = nlohmann::json::parse(slurp(json));
  EXPECT_EQ(j["end_reason"], "end of input");
  EXPECT_EQ(j["stdin"]["poses"], 2);
  EXPECT_EQ(j["stdin"]["bad_lines"], 1);
  EXPECT_EQ(j["commands"]["sent"], 3);
}

TEST(ToolProgram, SigintSendsAFinalDisengagedCommand) {
  ProgramFixture fx(TestDomain::kProgramSigint);
  const std::string json = temp_path("sigint.json"), err = temp_path("sigint.err");
  std::vector<std::string> args = fx.base_args(json);
  for (const char* a : {"--tool-id", "6", "hold", "--position", "0", "0", "-0.001"})
    args.emplace_back(a);
  Child child(args, -1, err);
  ASSERT_TRUE(child.started());
  ASSERT_TRUE(eventually([&] { return fx.server.commands().size() > 20; })) << slurp(err);
  child.signal(SIGINT);
  const std::optional<int> rc = child.wait_exit();
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 130) << slurp(err);
  const nlohmann::json j = nlohmann::json::parse(slurp(json));
  EXPECT_EQ(j["interrupted"], true);
  EXPECT_EQ(j["end_reason"], "interrupted (SIGINT)");
  EXPECT_NEAR(j["force_N"]["max"].get<double>(), 0.5, 1e-9);
  ASSERT_TRUE(eventually([&] { return !fx.server.commands().back().engaged; }));
  EXPECT_EQ(fx.server.commands().back().seq, j["commands"]["last_seq"].get<uint64_t>());
}

}  // namespace
}  // namespace kudaku::client::test
