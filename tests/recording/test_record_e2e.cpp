// kudaku-record end to end over loopback DDS: known samples published here, recorded by the
// program, and the file read by @mcap/core under node (an MCAP reader that is not ours); and a
// live session of kudaku-server and kudaku-tool whose every message is decoded by the MCAP
// tools' OMG IDL decoder (@foxglove/omgidl-serialization).
#include "child_process.hpp"
#include "dds/cdr.hpp"
#include "dds/kudaku_dds.hpp"
#include "mcap/reader.hpp"
#include "node_packages.hpp"
#include "test_files.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <dds/ddsi/ddsi_serdata.h>
#include <nlohmann/json.hpp>

#include <algorithm>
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
enum class TestDomain : dds_domainid_t { kSigint = 220, kKill9 = 221, kLive = 222, kHostileLoopStats = 223 };
// The derived scene channels' test (docs/foxglove.md): 170 (of 170..179).
constexpr int kSceneDomain = 170;
// Compression and splitting: 180..182 (of 180..189).
enum class LongDomain : dds_domainid_t { kCompression = 180, kSplit = 181, kSplitKill9 = 182 };

constexpr int kSamples = 200;

using ::kudaku::test::run_command;
std::string sh_quote(const std::string& s) { return ::kudaku::test::shell_quote(s); }
int run(const std::string& cmd, std::string& out) { return run_command(cmd, out); }

// @mcap/core, Foxglove's OMG IDL parser and CDR decoder, and Foxglove's published schema
// package (pinned to the versions the tests were written against), installed into the build
// tree once. No skipping: without them these tests fail.
void ensure_mcap_core() {
  ::kudaku::test::ensure_node_packages(KUDAKU_NPM, KUDAKU_NODE_PREFIX,
                                       {{"@mcap/core", "2.2.2"},
                                        {"@foxglove/omgidl-parser", "1.1.0"},
                                        {"@foxglove/omgidl-serialization", "1.0.3"},
                                        {"@foxglove/schemas", "2.1.0"},
                                        {"@mcap/support", "1.1.0"}});
}

int check_with_node(const std::string& file, const std::string& expect_json, std::string& out) {
  return run("NODE_PATH=" + sh_quote(std::string(KUDAKU_NODE_PREFIX) + "/node_modules") + " " +
                 KUDAKU_NODE + " " + sh_quote(KUDAKU_CHECK_MCAP_JS) + " " + sh_quote(file) +
                 " " + sh_quote(expect_json),
             out);
}

pid_t start_recorder(dds_domainid_t domain, const std::string& output,
                     const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {KUDAKU_RECORD_BIN, "--domain", std::to_string(domain),
                                   "--dds-config", dds::loopback_config(), "-o", output, "-q",
                                   "--topics", "Tool*", "--topics", "kudaku/SimStatus",
                                   "--topics", "SimControlRequest"};
  args.insert(args.end(), extra.begin(), extra.end());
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

// Publishes kSamples of ToolCommand, SimStatus and SimControlRequest once `readers` recorders
// matched, `spacing_us` apart.
void publish_known_samples(const dds::Participant& participant, uint32_t readers = 1,
                           int spacing_us = 1000) {
  dds::Topic<kudaku_ToolCommand> cmd_topic(participant);
  dds::Topic<kudaku_SimStatus> status_topic(participant);
  dds::Topic<kudaku_SimControlRequest> req_topic(participant);
  dds::Writer<kudaku_ToolCommand> cmd(cmd_topic);
  dds::Writer<kudaku_SimStatus> status(status_topic);
  dds::Writer<kudaku_SimControlRequest> req(req_topic);
  ASSERT_TRUE(cmd.wait_for_readers(readers, DDS_SECS(30)));
  ASSERT_TRUE(status.wait_for_readers(readers, DDS_SECS(30)));
  ASSERT_TRUE(req.wait_for_readers(readers, DDS_SECS(30)));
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
    std::this_thread::sleep_for(std::chrono::microseconds(spacing_us));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));  // delivered and flushed
}

const std::string kExpect =
    "{\"exact\": true, \"compression\": \"zstd\", \"counts\": {\"kudaku/ToolCommand\": " + std::to_string(kSamples) +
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

// A hostile participant on the domain sends a LoopStats whose DHEADER leaves every member out
// (XCDR2 little endian, DHEADER 0, then stray bytes: what fuzz_cdr_records found, docs/checks.md).
// Cyclone's receive path normalises it (accepted: an older, shorter version of the type) and
// stores it; a reader that deserialises it (dds_take) dies in Cyclone 0.10.2's dds_stream_read
// (abort(): a nested @appendable member that is not there). kudaku's readers of LoopStats,
// kudaku-record and kudaku-bridge, take serialised data (dds_takecdr) and never deserialise it:
// kudaku-record records the sample as received and ends normally, and decoding the recorded
// message (kudaku-sim --verify, kudaku-replay's tests, dds::decode) refuses it.
TEST(RecordE2e, AHostileShortLoopStatsIsRecordedNotFatal) {
  const auto domain = static_cast<dds_domainid_t>(TestDomain::kHostileLoopStats);
  dds::Domain dom(domain, dds::loopback_config());
  dds::Participant participant(dom);
  dds::Topic<kudaku_LoopStats> topic(participant);
  dds::Writer<kudaku_LoopStats> writer(topic);
  // The topic's sertype, from a well-formed sample taken back serialised (as tests/fuzz does).
  const dds_entity_t probe = dds_create_reader(participant.handle(), topic.handle(), nullptr, nullptr);
  ASSERT_GT(probe, 0);
  dds::Sample<kudaku_LoopStats> good;
  ASSERT_EQ(writer.write(good.get()), DDS_RETCODE_OK);
  const struct ddsi_sertype* sertype = nullptr;
  for (int i = 0; i < 200 && sertype == nullptr; ++i) {
    struct ddsi_serdata* sd = nullptr;
    dds_sample_info_t info;
    if (dds_takecdr(probe, &sd, 1, &info, DDS_ANY_STATE) == 1) {
      sertype = sd->type;
      ddsi_serdata_unref(sd);
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  ASSERT_NE(sertype, nullptr);
  ASSERT_EQ(dds_delete(probe), DDS_RETCODE_OK);

  const std::string file = tmp_path("hostile_loopstats.mcap");
  fs::remove(file);
  const pid_t rec = start_recorder(domain, file, {"--topics", "kudaku/LoopStats"});
  ASSERT_GT(rec, 0);
  const std::string typed_out = tmp_path("typed_loopstats_reader.txt");
  ::kudaku::test::Child typed({KUDAKU_TYPED_LOOPSTATS_READER_BIN, std::to_string(domain), "8"}, typed_out);
  ASSERT_TRUE(writer.wait_for_readers(2, DDS_SECS(30)));  // the recorder and the typed reader
  std::this_thread::sleep_for(std::chrono::milliseconds(500));

  const std::vector<std::uint8_t> hostile = {0x00, 0x09, 0x01, 0x2c, 0x00, 0x00, 0x00,
                                             0x00, 0x00, 0x00, 0x00, 0x80, 0xcb, 0x00};
  int sent = 0;
  for (int i = 0; i < 20; ++i) {
    ddsrt_iovec_t iov;
    iov.iov_base = const_cast<std::uint8_t*>(hostile.data());
    iov.iov_len = static_cast<ddsrt_iov_len_t>(hostile.size());
    struct ddsi_serdata* sd = ddsi_serdata_from_ser_iov(sertype, SDK_DATA, 1, &iov, hostile.size());
    ASSERT_NE(sd, nullptr) << "Cyclone's normaliser refused the bytes";  // accepted, as over the wire
    sd->timestamp.v = dds_time();
    ASSERT_EQ(dds_writecdr(writer.handle(), sd), DDS_RETCODE_OK);
    ++sent;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));

  // The hazard: the deserialising reader is killed by Cyclone (when a Cyclone update reads the
  // sample instead, this says so and docs/checks.md can drop the guard's reason).
  (void)typed.wait(30);
  EXPECT_TRUE(WIFSIGNALED(typed.status()) && WTERMSIG(typed.status()) == SIGABRT)
      << typed.status() << ": " << ::kudaku::test::slurp(typed_out);

  // kudaku-record took every sample serialised, is still running, and ends normally.
  ASSERT_EQ(::waitpid(rec, nullptr, WNOHANG), 0) << "kudaku-record ended";
  ASSERT_EQ(::kill(rec, SIGINT), 0);
  int st = 0;
  ASSERT_EQ(::waitpid(rec, &st, 0), rec);
  ASSERT_TRUE(WIFEXITED(st)) << st;
  EXPECT_EQ(WEXITSTATUS(st), 0);

  mcap::Reader reader(file);
  mcap::MessageView m;
  int recorded = 0, refused = 0;
  while (reader.next(m)) {
    if (reader.channel(m.channel_id).topic != "kudaku/LoopStats") continue;
    dds::Sample<kudaku_LoopStats> s;
    std::string error;
    ++recorded;
    // The body as sent (the wire pads it to a multiple of 4 and says so in the header's options).
    ASSERT_GE(m.data.size(), hostile.size());
    EXPECT_TRUE(std::equal(hostile.begin() + 4, hostile.end(), m.data.begin() + 4));
    if (!dds::decode(m.data, s, error) && error.find("leaves members of the type out") != std::string::npos)
      ++refused;
  }
  EXPECT_EQ(recorded, sent);
  EXPECT_EQ(refused, recorded);
}

int stop(pid_t pid, int sig) {
  ::kill(pid, sig);
  int st = 0;
  ::waitpid(pid, &st, 0);
  return st;
}

// --compression lz4 and none write what @mcap/core reads, every message with its bytes (the
// firstU32 checks), and zstd (the default) is smaller than none for the same messages.
TEST(RecordE2e, Lz4AndNoCompressionAreSelectable) {
  ensure_mcap_core();
  if (HasFatalFailure()) return;
  const auto domain = static_cast<dds_domainid_t>(LongDomain::kCompression);
  dds::Domain dom(domain, dds::loopback_config());
  dds::Participant participant(dom);
  const std::map<std::string, std::string> files = {
      {"lz4", tmp_path("lz4.mcap")}, {"none", tmp_path("none.mcap")}, {"zstd", tmp_path("zstd.mcap")}};
  std::map<std::string, pid_t> pids;
  for (const auto& [c, f] : files) {
    fs::remove(f);
    pids[c] = start_recorder(domain, f, {"--compression", c});
    ASSERT_GT(pids[c], 0);
  }
  publish_known_samples(participant, 3);
  for (const auto& [c, pid] : pids) {
    const int st = stop(pid, SIGINT);
    ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << c;
    std::string expect = kExpect;
    expect.replace(expect.find("\"zstd\""), 6, "\"" + (c == "none" ? std::string() : c) + "\"");
    std::string out;
    EXPECT_EQ(check_with_node(files.at(c), expect, out), 0) << c << ": " << out;
  }
  EXPECT_LT(fs::file_size(files.at("zstd")), fs::file_size(files.at("none")));
  // A level outside the compression's range is refused before anything is recorded.
  std::string out;
  EXPECT_EQ(run(std::string(KUDAKU_RECORD_BIN) + " --compression zstd --compression-level 40 -o " +
                    sh_quote(tmp_path("never.mcap")),
                out),
            2)
      << out;
  EXPECT_NE(out.find("--compression-level"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(tmp_path("never.mcap")));
}

// The parts of a split recording that exist, in order.
std::vector<std::string> parts_of(const std::string& base) {
  std::vector<std::string> parts;
  for (unsigned k = 0; fs::exists(::kudaku::mcap::split_part_path(base, k)); ++k)
    parts.push_back(::kudaku::mcap::split_part_path(base, k));
  return parts;
}

void remove_parts(const std::string& base) {
  for (unsigned k = 0; k < 100; ++k) fs::remove(::kudaku::mcap::split_part_path(base, k));
}

// Every message of the session once, in order: per topic sequences 1..kSamples.
void expect_one_session(::kudaku::mcap::Reader& r, bool all) {
  std::map<std::string, uint32_t> last;
  ::kudaku::mcap::MessageView m;
  while (r.next(m)) {
    uint32_t& seq = last[r.channel(m.channel_id).topic];
    ASSERT_EQ(m.sequence, seq + 1) << r.channel(m.channel_id).topic;
    seq = m.sequence;
  }
  for (const char* t : {"kudaku/ToolCommand", "kudaku/SimStatus", "kudaku/SimControlRequest"}) {
    if (all)
      EXPECT_EQ(last[t], static_cast<uint32_t>(kSamples)) << t;
    else
      EXPECT_GT(last[t], 0u) << t;
  }
}

// --split-duration: numbered files, each one a complete MCAP file for @mcap/core (summary,
// index, the kudaku.split metadata of its part), which kudaku's reader reads as one session.
TEST(RecordE2e, SplitRecordingIsCompleteFilesReadAsOneSession) {
  ensure_mcap_core();
  if (HasFatalFailure()) return;
  const auto domain = static_cast<dds_domainid_t>(LongDomain::kSplit);
  dds::Domain dom(domain, dds::loopback_config());
  dds::Participant participant(dom);
  const std::string base = tmp_path("split.mcap");
  remove_parts(base);
  const pid_t pid = start_recorder(domain, base, {"--split-duration", "0.4"});
  ASSERT_GT(pid, 0);
  publish_known_samples(participant, 1, 8000);  // 1.6 s
  const int st = stop(pid, SIGINT);
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  const auto parts = parts_of(base);
  ASSERT_GE(parts.size(), 3u);
  EXPECT_FALSE(fs::exists(base));
  std::string session;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    std::string out;
    ASSERT_EQ(check_with_node(parts[k], "{\"compression\": \"zstd\", \"channels\": 5}", out), 0)
        << parts[k] << ": " << out;
    const auto report = nlohmann::json::parse(out.substr(out.find('{')));
    ASSERT_EQ(report["metadata"].size(), 1u) << out;
    const auto& meta = report["metadata"][0];
    EXPECT_EQ(meta.value("name", ""), "kudaku.split");
    EXPECT_EQ(meta["metadata"].value("part", ""), std::to_string(k));
    if (k == 0) session = meta["metadata"].value("session", "");
    EXPECT_EQ(meta["metadata"].value("session", "x"), session);
  }
  ::kudaku::mcap::Reader r(::kudaku::mcap::session_files(base));
  EXPECT_EQ(r.files().size(), parts.size());
  EXPECT_TRUE(r.warnings().empty());
  EXPECT_FALSE(r.truncated());
  expect_one_session(r, true);
  // A later part alone: the missing ones are named as the recorder wrote them, not from the
  // name of the part that was given (split-0002-0000.mcap).
  ::kudaku::mcap::Reader last({parts.back()});
  ASSERT_EQ(last.warnings().size(), parts.size() - 1);
  for (std::size_t k = 0; k + 1 < parts.size(); ++k)
    EXPECT_EQ(last.warnings()[k], "part " + std::to_string(k) + " of the split recording (" +
                                      parts[k] + ") is not among the files");
}

// kill -9 while splitting: the finished parts are complete files; the last one is cut, read up
// to its last flush as part of the session, and --recover makes it complete again.
TEST(RecordE2e, Kill9WhileSplittingKeepsThePartsAndRecoversTheLast) {
  ensure_mcap_core();
  if (HasFatalFailure()) return;
  const auto domain = static_cast<dds_domainid_t>(LongDomain::kSplitKill9);
  dds::Domain dom(domain, dds::loopback_config());
  dds::Participant participant(dom);
  const std::string base = tmp_path("split-killed.mcap"), fixed = tmp_path("split-fixed.mcap");
  remove_parts(base);
  fs::remove(fixed);
  const pid_t pid = start_recorder(domain, base, {"--split-duration", "0.4"});
  ASSERT_GT(pid, 0);
  publish_known_samples(participant, 1, 8000);
  const int st = stop(pid, SIGKILL);
  ASSERT_TRUE(WIFSIGNALED(st));
  const auto parts = parts_of(base);
  ASSERT_GE(parts.size(), 2u);
  for (std::size_t k = 0; k + 1 < parts.size(); ++k) {
    std::string out;
    EXPECT_EQ(check_with_node(parts[k], "{}", out), 0) << parts[k] << ": " << out;
  }
  std::string out;
  EXPECT_NE(check_with_node(parts.back(), "{}", out), 0) << "the last part has no footer";
  {
    ::kudaku::mcap::Reader r(parts);
    EXPECT_TRUE(r.truncated());
    EXPECT_TRUE(r.files().back().truncated);
    expect_one_session(r, false);
  }
  out.clear();
  ASSERT_EQ(run(std::string(KUDAKU_RECORD_BIN) + " --recover " + sh_quote(parts.back()) + " " +
                    sh_quote(fixed),
                out),
            0)
      << out;
  out.clear();
  EXPECT_EQ(check_with_node(fixed, "{\"compression\": \"zstd\"}", out), 0) << out;
  std::vector<std::string> set(parts.begin(), parts.end() - 1);
  set.push_back(fixed);
  ::kudaku::mcap::Reader r(set);
  EXPECT_FALSE(r.truncated());
  EXPECT_TRUE(r.warnings().empty());
  expect_one_session(r, false);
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
  ASSERT_EQ(recorded.size(), 12u);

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

// The recorder's summary lines per channel: native ("  kudaku/X  N  rate  bytes unit  lost
// rejected") and derived ("  foxglove/X  N  rate  bytes unit  schema").
struct SummaryLine {
  long messages = 0, lost = 0;
};
std::map<std::string, SummaryLine> read_summary(const std::string& path) {
  std::map<std::string, SummaryLine> out;
  std::ifstream summary(path);
  for (std::string line; std::getline(summary, line);) {
    std::istringstream in(line);
    std::string topic, bytes, unit;
    double rate = 0;
    SummaryLine l;
    if (!(in >> topic) || (topic.rfind("kudaku/", 0) != 0 && topic.rfind("foxglove/", 0) != 0))
      continue;
    in >> l.messages >> rate >> bytes >> unit;
    if (topic.rfind("kudaku/", 0) == 0) in >> l.lost;
    out[topic] = l;
  }
  return out;
}

std::string node_run(const std::string& script, const std::vector<std::string>& args,
                     int& rc) {
  std::string cmd = "NODE_PATH=" + sh_quote(std::string(KUDAKU_NODE_PREFIX) + "/node_modules") +
                    " " + KUDAKU_NODE + " " + sh_quote(script);
  for (const auto& a : args) cmd += " " + sh_quote(a);
  std::string out;
  rc = run(cmd, out);
  return out;
}

// What the README's commands make: kudaku-server with config/server.yaml and its default scene
// (poke.yaml, BodyState every 10 ticks), kudaku-tool poking the block as scripts/demo.sh does,
// and `kudaku-record -o FILE.mcap` with its defaults. The file must open in Foxglove's
// libraries with the 3D scene channels decoding against Foxglove's published definitions and
// showing what the native topics hold (check_foxglove.cjs); a second recorder with --no-scene
// beside it writes the native channels alone.
TEST(RecordE2e, ReadmeRecordingShowsTheSceneInFoxgloveSchemas) {
  ensure_mcap_core();
  if (HasFatalFailure()) return;
  using kudaku::test::Child;
  const std::string domain = std::to_string(kSceneDomain);
  const std::string src = KUDAKU_SOURCE_DIR, file = tmp_path("scene.mcap"),
                    native_only = tmp_path("scene-native.mcap");
  fs::remove(file);
  fs::remove(native_only);
  const std::string cfg = src + "/config/cyclonedds.xml";
  Child server({KUDAKU_SERVER_BIN, "-c", src + "/config/server.yaml", "--scene",
                src + "/config/scenes/poke.yaml", "--domain", domain, "--dds-config", cfg},
               tmp_path("scene-server.log"));
  Child recorder({KUDAKU_RECORD_BIN, "-o", file, "-q", "--domain", domain, "--dds-config", cfg},
                 tmp_path("scene-record.out"), tmp_path("scene-record.err"));
  Child plain({KUDAKU_RECORD_BIN, "-o", native_only, "-q", "--no-scene", "--domain", domain,
               "--dds-config", cfg},
              tmp_path("scene-native.out"), tmp_path("scene-native.err"));
  Child tool({KUDAKU_TOOL_BIN, "--tool-id", "1", "--wait-server", "20", "--duration", "4", "-q",
              "--domain", domain, "--dds-config", cfg, "poke", "--start", "0.0021", "-0.0013",
              "0.07", "--target", "0.0021", "-0.0013", "0.049", "--depth", "0.005", "--speed",
              "0.02", "--dwell", "0.5", "--pause", "0.3", "--repeat", "1000"},
             tmp_path("scene-tool.out"));
  ASSERT_EQ(tool.wait(60), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ::kill(recorder.pid(), SIGINT);
  ::kill(plain.pid(), SIGINT);
  ASSERT_EQ(recorder.wait(30), 0);
  ASSERT_EQ(plain.wait(30), 0);
  server.stop();

  const auto summary = read_summary(tmp_path("scene-record.out"));
  ASSERT_EQ(summary.size(), 15u) << "twelve native and three derived channels";
  nlohmann::json expect = {{"exact", true}, {"counts", nlohmann::json::object()},
                           {"types", {{"foxglove/bodies", "foxglove::SceneUpdate"},
                                      {"foxglove/tools", "foxglove::SceneUpdate"},
                                      {"foxglove/tf", "foxglove::FrameTransform"}}}};
  for (const auto& [topic, line] : summary) expect["counts"][topic] = line.messages;
  std::string checked;
  EXPECT_EQ(check_with_node(file, expect.dump(), checked), 0) << checked;

  // Every message, native and derived, decodes with the schema text in the file.
  int rc = 0;
  std::string out = node_run(KUDAKU_DECODE_MCAP_JS, {file, src + "/config/scenes/poke.yaml"}, rc);
  ASSERT_EQ(rc, 0) << out;
  auto decoded = nlohmann::json::parse(out.substr(out.find('{')));
  for (const auto& [topic, line] : summary)
    EXPECT_EQ(decoded["counts"].value(topic, 0L), line.messages) << topic;

  // The derived channels against Foxglove's published definitions and the native topics.
  out = node_run(KUDAKU_CHECK_FOXGLOVE_JS, {file, "30", "0.05"}, rc);
  std::printf("%s", out.c_str());
  ASSERT_EQ(rc, 0) << out;
  const auto report = nlohmann::json::parse(out.substr(out.find('{')));
  EXPECT_EQ(report["definitions"].value("types", 0), 22) << "SceneUpdate, FrameTransform and "
                                                            "the 20 types they use";
  for (const char* topic : {"foxglove/bodies", "foxglove/tools", "foxglove/tf"})
    EXPECT_EQ(report["counts"].value(topic, 0L), summary.at(topic).messages) << topic;
  // About 4 s of two bodies at 30 Hz from BodyState at 100 Hz: every frame checked.
  EXPECT_GT(report.value("statesCompared", 0), 150);
  EXPECT_EQ(report.value("framesChecked", 0), report.value("statesCompared", 0));
  EXPECT_GT(report.value("arrowsCompared", 0), 60);
  EXPECT_GT(report.value("transformsCompared", 0), 60);
  // The derived channels are thinned; the native BodyState is recorded whole.
  EXPECT_LT(summary.at("foxglove/bodies").messages, summary.at("kudaku/BodyState").messages / 2);

  // --no-scene: the twelve native channels only.
  const auto native = read_summary(tmp_path("scene-native.out"));
  EXPECT_EQ(native.size(), 12u);
  EXPECT_EQ(native.count("foxglove/bodies"), 0u);
  nlohmann::json expect_native = {{"counts", {{"kudaku/BodyState", 1}}},
                                  {"channels", 12}};
  checked.clear();
  EXPECT_EQ(check_with_node(native_only, expect_native.dump(), checked), 0) << checked;
  EXPECT_EQ(checked.find("foxglove/"), std::string::npos) << checked;
}

}  // namespace
}  // namespace kudaku::recorder::test
