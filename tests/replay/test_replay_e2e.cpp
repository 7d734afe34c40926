// kudaku-replay end to end over loopback DDS: known samples published here and recorded by
// kudaku-record (domain 230); the file replayed by kudaku-replay while a second kudaku-record
// records (domain 231); the second file must hold the same messages (topics, counts, CDR bytes,
// order per topic), or exactly the selected subset for --topics and --from.
#include "dds/kudaku_dds.hpp"
#include "mcap/reader.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace fs = std::filesystem;
namespace mcap = kudaku::mcap;
using namespace kudaku;

// Loopback domain ids of tests/replay (ids above 231 have no UDP ports in config/cyclonedds.xml;
// 230 and 231 are the ones no other test area uses), with test_config()'s discovery tag.
constexpr dds_domainid_t kRecordDomain = 230;
constexpr dds_domainid_t kReplayDomain = 231;
constexpr int kSamples = 200;

// The loopback configuration with a discovery tag of this test process: only participants with
// the same tag discover each other, so another process that happens to use domain 230 or 231
// (a developer's session, another checkout's tests) can neither add readers nor messages.
const std::string& test_config() {
  static const std::string config = [] {
    std::string c = dds::loopback_config();
    const std::string tag =
        "<Discovery><Tag>kudaku-replay-test-" + std::to_string(::getpid()) + "</Tag>";
    const auto at = c.find("<Discovery>");
    if (at != std::string::npos) c.replace(at, std::string("<Discovery>").size(), tag);
    return c;
  }();
  return config;
}

std::string tmp_path(const std::string& name) {
  fs::create_directories(KUDAKU_TEST_TMP);
  return std::string(KUDAKU_TEST_TMP) + "/" + name;
}

pid_t spawn(std::vector<std::string> args) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int st = 0;
  if (::waitpid(pid, &st, 0) != pid) return -1;
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
}

pid_t start_recorder(dds_domainid_t domain, const std::string& output) {
  fs::remove(output);
  return spawn({KUDAKU_RECORD_BIN, "--domain", std::to_string(domain), "--dds-config",
                test_config(), "-o", output, "-q"});
}

int stop_recorder(pid_t pid) {
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // delivered and flushed
  if (::kill(pid, SIGINT) != 0) return -1;
  return wait_exit(pid);
}

// Publishes kSamples each of ToolCommand (best-effort), SimStatus (best-effort) and
// SimControlRequest (reliable), with distinct contents, about 1 ms apart.
void publish_known_samples(dds_domainid_t domain) {
  dds::Domain dom(domain, test_config());
  dds::Participant participant(dom);
  dds::Topic<kudaku_ToolCommand> cmd_topic(participant);
  dds::Topic<kudaku_SimStatus> status_topic(participant);
  dds::Topic<kudaku_SimControlRequest> req_topic(participant);
  dds::Writer<kudaku_ToolCommand> cmd(cmd_topic);
  dds::Writer<kudaku_SimStatus> status(status_topic);
  dds::Writer<kudaku_SimControlRequest> req(req_topic);
  ASSERT_TRUE(cmd.wait_for_readers(1, DDS_SECS(60)));
  ASSERT_TRUE(status.wait_for_readers(1, DDS_SECS(60)));
  ASSERT_TRUE(req.wait_for_readers(1, DDS_SECS(60)));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the recorder's side matches too
  for (int i = 0; i < kSamples; ++i) {
    kudaku_ToolCommand c{};
    c.tool_id = 7;
    c.seq = static_cast<uint64_t>(i + 1);
    c.orientation[0] = 1.0;
    c.position[0] = 0.001 * i;
    c.engaged = (i % 3) != 0;
    ASSERT_EQ(cmd.write(c), DDS_RETCODE_OK);
    kudaku_SimStatus s{};
    s.tick = static_cast<uint64_t>(1000 + i);
    s.run_state = kudaku_RUN_STATE_RUNNING;
    ASSERT_EQ(status.write(s), DDS_RETCODE_OK);
    kudaku_SimControlRequest r{};
    std::snprintf(r.client_id, sizeof r.client_id, "replay-test-%d", i);
    r.request_id = static_cast<uint64_t>(i + 1);
    r.command = kudaku_CONTROL_PAUSE;
    ASSERT_EQ(req.write(r), DDS_RETCODE_OK);
    std::this_thread::sleep_for(std::chrono::microseconds(1000));
  }
  (void)dds_wait_for_acks(req.handle(), DDS_SECS(30));
}

// Records the known samples once per test into `file`.
void record_source(const std::string& file) {
  const pid_t rec = start_recorder(kRecordDomain, file);
  ASSERT_GT(rec, 0);
  publish_known_samples(kRecordDomain);
  if (::testing::Test::HasFatalFailure()) {
    ::kill(rec, SIGKILL);
    wait_exit(rec);
    return;
  }
  ASSERT_EQ(stop_recorder(rec), 0);
}

// Replays `source` with `extra` options while a second recorder writes `output`.
void replay_and_record(const std::string& source, const std::string& output,
                       const std::vector<std::string>& extra) {
  const pid_t rec = start_recorder(kReplayDomain, output);
  ASSERT_GT(rec, 0);
  std::vector<std::string> args = {KUDAKU_REPLAY_BIN, source, "--domain",
                                   std::to_string(kReplayDomain), "--dds-config",
                                   test_config(), "-q", "--wait-readers", "60"};
  args.insert(args.end(), extra.begin(), extra.end());
  const int replay_rc = wait_exit(spawn(args));
  EXPECT_EQ(stop_recorder(rec), 0);
  ASSERT_EQ(replay_rc, 0);
}

// Per topic, the CDR payloads in log_time order.
using Payloads = std::map<std::string, std::vector<std::vector<uint8_t>>>;

Payloads payloads(const mcap::File& f, uint64_t from_log_time = 0) {
  Payloads out;
  for (const auto& m : f.messages) {
    if (m.log_time < from_log_time) continue;
    const auto d = f.data(m);
    out[f.channel(m).topic].emplace_back(d.begin(), d.end());
  }
  return out;
}

mcap::File read_sorted(const std::string& path) {
  auto f = mcap::read_file(path);
  EXPECT_FALSE(f.truncated) << path;
  f.stable_sort_by_log_time();
  return f;
}

void expect_same(const Payloads& expected, const Payloads& got) {
  for (const auto& [topic, list] : expected) {
    if (list.empty()) continue;
    const auto it = got.find(topic);
    ASSERT_NE(it, got.end()) << topic << " missing from the replayed recording";
    ASSERT_EQ(it->second.size(), list.size()) << topic;
    for (std::size_t i = 0; i < list.size(); ++i)
      ASSERT_EQ(it->second[i], list[i]) << topic << " message " << i << " differs";
  }
  for (const auto& [topic, list] : got) {
    if (!list.empty()) {
      EXPECT_TRUE(expected.contains(topic) && !expected.at(topic).empty())
          << topic << " was replayed but not expected (" << list.size() << " messages)";
    }
  }
}

TEST(ReplayE2e, RecordReplayRecordGivesTheSameMessages) {
  const std::string a = tmp_path("source.mcap"), b = tmp_path("replayed.mcap");
  record_source(a);
  if (HasFatalFailure()) return;
  const auto fa = read_sorted(a);
  const auto pa = payloads(fa);
  for (const char* t : {"kudaku/ToolCommand", "kudaku/SimStatus", "kudaku/SimControlRequest"}) {
    ASSERT_TRUE(pa.contains(t)) << t;
    EXPECT_EQ(pa.at(t).size(), static_cast<std::size_t>(kSamples)) << t;
  }
  replay_and_record(a, b, {"--rate", "2"});
  if (HasFatalFailure()) return;
  const auto fb = read_sorted(b);
  expect_same(pa, payloads(fb));
  // Schemas carried over: the same type per topic.
  for (const auto& [id, ch] : fb.channels) {
    if (!pa.contains(ch.topic)) continue;
    for (const auto& [ida, cha] : fa.channels) {
      if (cha.topic == ch.topic) {
        EXPECT_EQ(fb.schemas.at(ch.schema_id).name, fa.schemas.at(cha.schema_id).name);
      }
    }
  }
  std::printf("replayed %zu messages of %zu topics identically\n", fb.messages.size(), pa.size());
}

TEST(ReplayE2e, TopicsSelectsASubset) {
  const std::string a = tmp_path("source-topics.mcap"), b = tmp_path("replayed-topics.mcap");
  record_source(a);
  if (HasFatalFailure()) return;
  auto expected = payloads(read_sorted(a));
  expected.erase("kudaku/SimStatus");
  replay_and_record(a, b, {"--topics", "Tool*", "--topics", "kudaku/SimControlRequest"});
  if (HasFatalFailure()) return;
  expect_same(expected, payloads(read_sorted(b)));
}

TEST(ReplayE2e, FromStartsAtAnOffset) {
  const std::string a = tmp_path("source-from.mcap"), b = tmp_path("replayed-from.mcap");
  record_source(a);
  if (HasFatalFailure()) return;
  const auto fa = read_sorted(a);
  ASSERT_FALSE(fa.messages.empty());
  const uint64_t first = fa.messages.front().log_time, last = fa.messages.back().log_time;
  ASSERT_GT(last, first);
  const double from_s = static_cast<double>(last - first) * 1e-9 / 2;
  char from_arg[32];
  std::snprintf(from_arg, sizeof from_arg, "%.9f", from_s);
  // The same rule as kudaku-replay: log_time >= first + from (from parsed back as it prints).
  const auto cut = first + static_cast<uint64_t>(std::stod(from_arg) * 1e9);
  const auto expected = payloads(fa, cut);
  std::size_t n = 0;
  for (const auto& [t, l] : expected) n += l.size();
  ASSERT_GT(n, 0u);
  ASSERT_LT(n, fa.messages.size());
  replay_and_record(a, b, {"--from", from_arg});
  if (HasFatalFailure()) return;
  expect_same(expected, payloads(read_sorted(b)));
}

}  // namespace
