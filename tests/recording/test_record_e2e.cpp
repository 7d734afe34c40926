// kudaku-record end to end over loopback DDS: known samples published here, recorded by the
// program, and the file read by @mcap/core under node (an MCAP reader that is not ours); and a
// live session of kudaku-server and kudaku-tool whose every message is decoded by the MCAP
// tools' OMG IDL decoder (@foxglove/omgidl-serialization).
#include "child_process.hpp"
#include "dds/kudaku_dds.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <array>
#include <fstream>
#include <map>
#include <sstream>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

namespace kudaku::recorder::test {
namespace {

namespace fs = std::filesystem;

// Loopback domain ids of tests/recording: 220..229.
enum class TestDomain : dds_domainid_t { kSigint = 220, kKill9 = 221, kLive = 222 };

constexpr int kSamples = 200;

std::string sh_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Runs a shell command; returns its exit status and appends its output to `out`.
int run(const std::string& cmd, std::string& out) {
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) return -1;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), p) != nullptr) out += buf.data();
  const int st = ::pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

// Installs @mcap/core and Foxglove's OMG IDL parser and CDR decoder (pinned to the versions the
// tests were written against) into the build tree once. No skipping: without them these tests
// fail.
void ensure_mcap_core() {
  const std::string prefix = KUDAKU_NODE_PREFIX;
  const char* packages[] = {"@mcap/core", "@foxglove/omgidl-parser",
                            "@foxglove/omgidl-serialization"};
  bool all = true;
  for (const char* p : packages)
    all = all && fs::exists(prefix + "/node_modules/" + p + "/package.json");
  if (all) return;
  fs::create_directories(prefix);
  std::string out;
  const int rc = run(std::string(KUDAKU_NPM) + " install --prefix " + sh_quote(prefix) +
                         " --no-audit --no-fund @mcap/core@2.2.2 @foxglove/omgidl-parser@1.1.0 "
                         "@foxglove/omgidl-serialization@1.0.3",
                     out);
  ASSERT_EQ(rc, 0) << "npm install failed (is the npm registry reachable?):\n" << out;
  for (const char* p : packages)
    ASSERT_TRUE(fs::exists(prefix + "/node_modules/" + p + "/package.json")) << p << ": " << out;
}

int check_with_node(const std::string& file, const std::string& expect_json, std::string& out) {
  return run("NODE_PATH=" + sh_quote(std::string(KUDAKU_NODE_PREFIX) + "/node_modules") + " " +
                 KUDAKU_NODE + " " + sh_quote(KUDAKU_CHECK_MCAP_JS) + " " + sh_quote(file) +
                 " " + sh_quote(expect_json),
             out);
}

pid_t start_recorder(dds_domainid_t domain, const std::string& output) {
  std::vector<std::string> args = {KUDAKU_RECORD_BIN, "--domain", std::to_string(domain),
                                   "--dds-config", dds::loopback_config(), "-o", output, "-q",
                                   "--topics", "Tool*", "--topics", "kudaku/SimStatus",
                                   "--topics", "SimControlRequest"};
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

// Publishes kSamples of ToolCommand, SimStatus and SimControlRequest once the recorder matched.
void publish_known_samples(const dds::Participant& participant) {
  dds::Topic<kudaku_ToolCommand> cmd_topic(participant);
  dds::Topic<kudaku_SimStatus> status_topic(participant);
  dds::Topic<kudaku_SimControlRequest> req_topic(participant);
  dds::Writer<kudaku_ToolCommand> cmd(cmd_topic);
  dds::Writer<kudaku_SimStatus> status(status_topic);
  dds::Writer<kudaku_SimControlRequest> req(req_topic);
  ASSERT_TRUE(cmd.wait_for_readers(1, DDS_SECS(30)));
  ASSERT_TRUE(status.wait_for_readers(1, DDS_SECS(30)));
  ASSERT_TRUE(req.wait_for_readers(1, DDS_SECS(30)));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the recorder's side matches too
  for (int i = 0; i < kSamples; ++i) {
    kudaku_ToolCommand c{};
    c.tool_id = 7;
    c.seq = static_cast<uint64_t>(i + 1);
    c.orientation[0] = 1.0;
    c.engaged = true;
    ASSERT_EQ(cmd.write(c), DDS_RETCODE_OK);
    kudaku_SimStatus s{};
    s.tick = static_cast<uint64_t>(i);
    s.run_state = kudaku_RUN_STATE_RUNNING;
    ASSERT_EQ(status.write(s), DDS_RETCODE_OK);
    kudaku_SimControlRequest r{};
    std::snprintf(r.client_id, sizeof r.client_id, "test-%d", i % 4);
    r.request_id = static_cast<uint64_t>(i + 1);
    r.command = kudaku_CONTROL_PAUSE;
    ASSERT_EQ(req.write(r), DDS_RETCODE_OK);
    std::this_thread::sleep_for(std::chrono::microseconds(1000));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // delivered and flushed
}

const std::string kExpect =
    "{\"exact\": true, \"counts\": {\"kudaku/ToolCommand\": " + std::to_string(kSamples) +
    ", \"kudaku/SimStatus\": " + std::to_string(kSamples) +
    ", \"kudaku/SimControlRequest\": " + std::to_string(kSamples) +
    ", \"kudaku/ToolFeedback\": 0}, \"types\": {\"kudaku/ToolCommand\": \"kudaku::ToolCommand\", "
    "\"kudaku/SimStatus\": \"kudaku::SimStatus\", \"kudaku/SimControlRequest\": "
    "\"kudaku::SimControlRequest\"}, \"firstU32\": {\"kudaku/ToolCommand\": 7, "
    "\"kudaku/SimStatus\": 0}}";

std::string tmp_path(const std::string& name) {
  fs::create_directories(KUDAKU_TEST_TMP);
  return std::string(KUDAKU_TEST_TMP) + "/" + name;
}

TEST(RecordE2e, SigintClosesAFileThatMcapCoreReads) {
  ensure_mcap_core();
  if (HasFatalFailure()) return;
  const auto domain = static_cast<dds_domainid_t>(TestDomain::kSigint);
  dds::Domain dom(domain, dds::loopback_config());
  dds::Participant participant(dom);
  const std::string file = tmp_path("e2e.mcap");
  fs::remove(file);
  const pid_t pid = start_recorder(domain, file);
  ASSERT_GT(pid, 0);
  publish_known_samples(participant);
  ASSERT_EQ(::kill(pid, SIGINT), 0);
  int st = 0;
  ASSERT_EQ(::waitpid(pid, &st, 0), pid);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 0);
  std::string out;
  EXPECT_EQ(check_with_node(file, kExpect, out), 0) << out;
  std::printf("%s", out.c_str());
}

TEST(RecordE2e, Kill9RecordingIsRecovered) {
  ensure_mcap_core();
  if (HasFatalFailure()) return;
  const auto domain = static_cast<dds_domainid_t>(TestDomain::kKill9);
  dds::Domain dom(domain, dds::loopback_config());
  dds::Participant participant(dom);
  const std::string file = tmp_path("killed.mcap"), fixed = tmp_path("killed-recovered.mcap");
  fs::remove(file);
  fs::remove(fixed);
  const pid_t pid = start_recorder(domain, file);
  ASSERT_GT(pid, 0);
  publish_known_samples(participant);
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  int st = 0;
  ASSERT_EQ(::waitpid(pid, &st, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(st));

  std::string out;
  EXPECT_NE(check_with_node(file, "{}", out), 0) << "a killed file has no footer: " << out;
  out.clear();
  ASSERT_EQ(run(std::string(KUDAKU_RECORD_BIN) + " --recover " + sh_quote(file) + " " +
                    sh_quote(fixed),
                out),
            0)
      << out;
  std::printf("%s", out.c_str());
  out.clear();
  EXPECT_EQ(check_with_node(fixed, kExpect, out), 0) << out;
}

// A live session: kudaku-server (poke.yaml, BodyState every tick) with kudaku-tool poking the
// block, recorded with every topic. Every message must decode with the MCAP tools' decoder, the
// decoded counts must equal what the recorder reports it received (with no DDS sample lost), and
// the content must hang together (decode_mcap.cjs).
TEST(RecordE2e, LiveSessionDecodesWithTheMcapToolsDecoder) {
  ensure_mcap_core();
  if (HasFatalFailure()) return;
  using kudaku::test::Child;
  const std::string domain = std::to_string(static_cast<int>(TestDomain::kLive));
  const std::string src = KUDAKU_SOURCE_DIR, file = tmp_path("live.mcap");
  fs::remove(file);
  const std::string cfg = src + "/config/cyclonedds.xml";
  Child server({KUDAKU_SERVER_BIN, "-c", src + "/config/server.yaml", "--scene",
                src + "/config/scenes/poke.yaml", "--state-every", "1", "--domain", domain,
                "--dds-config", cfg},
               tmp_path("live-server.log"));
  Child recorder({KUDAKU_RECORD_BIN, "-o", file, "-q", "--domain", domain, "--dds-config", cfg},
                 tmp_path("live-record.out"), tmp_path("live-record.err"));
  Child tool({KUDAKU_TOOL_BIN, "--tool-id", "1", "--duration", "3", "-q", "--domain", domain,
              "--dds-config", cfg, "poke", "--start", "0.0021", "-0.0013", "0.07", "--target",
              "0.0021", "-0.0013", "0.049", "--depth", "0.005", "--speed", "0.03"},
             tmp_path("live-tool.out"));
  ASSERT_EQ(tool.wait(60), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ::kill(recorder.pid(), SIGINT);
  ASSERT_EQ(recorder.wait(30), 0);
  server.stop();

  // The recorder's summary: "  kudaku/X   N   rate   bytes   lost   rejected" per topic.
  std::map<std::string, long> recorded;
  std::ifstream summary(tmp_path("live-record.out"));
  for (std::string line; std::getline(summary, line);) {
    std::istringstream in(line);
    std::string topic;
    long n = 0, lost = 0, rejected = 0;
    double rate = 0;
    std::string bytes, unit;
    if (!(in >> topic) || topic.rfind("kudaku/", 0) != 0) continue;
    in >> n >> rate >> bytes >> unit >> lost >> rejected;
    recorded[topic] = n;
    EXPECT_EQ(lost, 0) << line;
  }
  ASSERT_EQ(recorded.size(), 11u);

  // Schemas and channels through @mcap/core's index: one channel per topic, each with its type's
  // schema, and the Statistics counts equal to the recorder's.
  nlohmann::json expect = {{"exact", true}, {"counts", nlohmann::json::object()},
                           {"types", nlohmann::json::object()}};
  for (const auto& [topic, n] : recorded) {
    expect["counts"][topic] = n;
    expect["types"][topic] = "kudaku::" + topic.substr(std::string("kudaku/").size());
  }
  std::string checked;
  EXPECT_EQ(check_with_node(file, expect.dump(), checked), 0) << checked;

  std::string out;
  ASSERT_EQ(run("NODE_PATH=" + sh_quote(std::string(KUDAKU_NODE_PREFIX) + "/node_modules") + " " +
                    KUDAKU_NODE + " " + sh_quote(KUDAKU_DECODE_MCAP_JS) + " " + sh_quote(file) +
                    " " + sh_quote(src + "/config/scenes/poke.yaml"),
                out),
            0)
      << out;
  std::printf("%s", out.c_str());
  const auto report = nlohmann::json::parse(out.substr(out.find('{')));
  for (const auto& [topic, n] : recorded)
    EXPECT_EQ(report["counts"].value(topic, 0L), n) << topic;
  EXPECT_GT(report["counts"].value("kudaku/SimStatus", 0L), 2000);
  EXPECT_GT(report["counts"].value("kudaku/BodyState", 0L), 2000);  // two bodies, every tick
  EXPECT_GT(report.value("feedbackTouching", 0), 0) << "the tool never touched the block";
  // Loss on loopback is rare; more than 1 % of the ticks would be a recorder problem.
  EXPECT_LT(report.value("statusLostTicks", 0), report["counts"].value("kudaku/SimStatus", 0L) / 100);
}

}  // namespace
}  // namespace kudaku::recorder::test
