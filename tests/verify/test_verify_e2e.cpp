// kudaku-sim --verify end to end. One live session per run of the suite: kudaku-server with
// config/scenes/poke.yaml on loopback domain 50, kudaku-record --reset, kudaku-tool poking the
// block; then a second recording started mid-generation without --reset. Each test verifies the
// live file or a copy of it altered in one known place.
#include "test_files.hpp"
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "dds/cdr.hpp"
#include "mcap/reader.hpp"
#include "recorder/mcap_writer.hpp"

namespace {

using kudaku::test::slurp;

namespace fs = std::filesystem;
using kudaku::test::Child;
const std::string kSrc = KUDAKU_SOURCE_DIR;
constexpr int kDomain = 50;  // tests/verify owns domain ids 50-54


std::vector<std::string> dds_args() {
  return {"--domain", std::to_string(kDomain), "--dds-config", kSrc + "/config/cyclonedds.xml"};
}

struct VerifyRun {
  int exit_code = -1;
  nlohmann::json json;
  std::string output;
};

VerifyRun run_verify(const std::string& dir, const std::string& file) {
  const std::string json_path = dir + "/verify.json", out = dir + "/verify.out";
  fs::remove(json_path);
  Child sim({KUDAKU_SIM_BIN, "--verify", file, "--json", json_path}, out);
  VerifyRun r;
  r.exit_code = sim.wait(120);
  r.output = slurp(out);
  std::ifstream j(json_path);
  if (j) r.json = nlohmann::json::parse(j, nullptr, /*allow_exceptions=*/false);
  return r;
}

// Copies `in` to `out` through kudaku's MCAP writer, letting `alter` change message bytes (or
// leave them empty: the message is dropped). Returns how many messages `alter` changed.
int rewrite(const std::string& in, const std::string& out,
            const std::function<bool(const std::string& topic, std::vector<uint8_t>&)>& alter,
            kudaku::recorder::mcap::WriterOptions options = {}) {
  const kudaku::mcap::File f = kudaku::mcap::read_file(in);
  kudaku::recorder::mcap::Writer w(out, std::move(options));
  std::map<uint16_t, uint16_t> schema_ids, channel_ids;
  for (const auto& [id, s] : f.schemas) schema_ids[id] = w.add_schema(s.name, s.encoding, s.data);
  for (const auto& [id, c] : f.channels)
    channel_ids[id] = w.add_channel(schema_ids.at(c.schema_id), c.topic, c.message_encoding,
                                    c.metadata);
  int changed = 0;
  for (const auto& m : f.messages) {
    const auto data = f.data(m);
    std::vector<uint8_t> bytes(data.begin(), data.end());
    if (alter(f.channel(m).topic, bytes)) ++changed;
    if (bytes.empty()) continue;
    w.write_message(channel_ids.at(m.channel_id), m.sequence, m.log_time, m.publish_time, bytes);
  }
  w.close();
  return changed;
}

// Replaces the first occurrence of `from` (8 bytes) after the 4-byte header by `to`.
bool replace_u64(std::vector<uint8_t>& bytes, const void* from, const void* to) {
  for (std::size_t i = 4; i + 8 <= bytes.size(); ++i)
    if (std::memcmp(bytes.data() + i, from, 8) == 0) {
      std::memcpy(bytes.data() + i, to, 8);
      return true;
    }
  return false;
}

class VerifyE2E : public ::testing::Test {
 protected:
  static inline std::string dir_;
  static inline std::string live_, late_;
  static inline std::string setup_error_;

  static void SetUpTestSuite() {
    dir_ = (fs::temp_directory_path() / ("kudaku-verify-" + std::to_string(::getpid()))).string();
    fs::create_directories(dir_);
    live_ = dir_ + "/live.mcap";
    late_ = dir_ + "/late.mcap";
    std::vector<std::string> server = {KUDAKU_SERVER_BIN, "-c", kSrc + "/config/server.yaml",
                                       "--scene", kSrc + "/config/scenes/poke.yaml"};
    for (auto& a : dds_args()) server.push_back(a);
    Child srv(server, dir_ + "/server.log");

    std::vector<std::string> rec = {KUDAKU_RECORD_BIN, "--reset", "-q", "-o", live_};
    for (auto& a : dds_args()) rec.push_back(a);
    Child recorder(rec, dir_ + "/record.out", dir_ + "/record.err");
    // Wait for the reset: from then on the recording holds the generation from tick 0.
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (slurp(dir_ + "/record.err").find("server reset") == std::string::npos) {
      if (std::chrono::steady_clock::now() > until || !recorder.running()) {
        setup_error_ = "kudaku-record --reset did not reset the server: " +
                       slurp(dir_ + "/record.err") + "\nserver: " + slurp(dir_ + "/server.log");
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    // The tool of poke.yaml is body 1; its tip starts 21 mm above the block: press 5 mm into it.
    std::vector<std::string> tool = {KUDAKU_TOOL_BIN, "--tool-id", "1", "--duration", "3", "-q"};
    for (auto& a : dds_args()) tool.push_back(a);
    for (const char* a : {"poke", "--start", "0.0021", "-0.0013", "0.07", "--target", "0.0021",
                          "-0.0013", "0.049", "--depth", "0.005", "--speed", "0.03", "--dwell",
                          "0.3", "--repeat", "3"})
      tool.emplace_back(a);
    Child t(tool, dir_ + "/tool.out");
    if (t.wait(30) != 0) setup_error_ = "kudaku-tool failed: " + slurp(dir_ + "/tool.out");
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    recorder.stop();  // SIGTERM: the recorder closes the file properly

    // A second recording of the same, running generation, started late and without --reset.
    std::vector<std::string> late = {KUDAKU_RECORD_BIN, "-q", "--duration", "1", "-o", late_};
    for (auto& a : dds_args()) late.push_back(a);
    Child late_rec(late, dir_ + "/late.out");
    if (late_rec.wait(30) != 0) setup_error_ += "late kudaku-record failed";
  }

  static void TearDownTestSuite() {
    if (!::testing::Test::HasFailure()) fs::remove_all(dir_);
  }

  void SetUp() override { ASSERT_TRUE(setup_error_.empty()) << setup_error_; }
};

TEST_F(VerifyE2E, LiveSessionVerifiesWithNoDifference) {
  // The session did poke: the tool touched the block on many ticks.
  const kudaku::mcap::File f = kudaku::mcap::read_file(live_);
  std::uint32_t max_contacts = 0;
  for (const auto& m : f.messages) {
    if (f.channel(m).topic != "kudaku/ToolFeedback") continue;
    kudaku::dds::Sample<kudaku_ToolFeedback> fb;
    std::string error;
    ASSERT_TRUE(kudaku::dds::decode(f.data(m), fb, error)) << error;
    max_contacts = std::max(max_contacts, fb->contact_count);
  }
  EXPECT_GT(max_contacts, 0u) << "the tool never touched the block";

  const VerifyRun r = run_verify(dir_, live_);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.json.value("result", ""), "match") << r.output;
  EXPECT_GT(r.json.value("ticks_compared", 0), 1500) << r.output;
  // The reset's generation is among those verified (generation 0 too when the recorder
  // matched before the server's first tick).
  bool reset_generation = false;
  for (const auto& g : r.json["generations"])
    if (g.value("generation", 0) == 1 && g.value("result", "") == "match") reset_generation = true;
  EXPECT_TRUE(reset_generation) << r.output;
  EXPECT_NE(r.output.find("recorded ticks match"), std::string::npos) << r.output;
}

// The recorded ticks of one topic, from its messages.
template <typename T>
std::vector<std::uint64_t> ticks_of(const std::string& file, const char* topic,
                                    std::uint32_t generation) {
  const kudaku::mcap::File f = kudaku::mcap::read_file(file);
  std::vector<std::uint64_t> ticks;
  for (const auto& m : f.messages) {
    if (f.channel(m).topic != topic) continue;
    kudaku::dds::Sample<T> s;
    std::string error;
    if (kudaku::dds::decode(f.data(m), s, error) && s->generation == generation)
      ticks.push_back(s->tick);
  }
  return ticks;
}

TEST_F(VerifyE2E, AlteredStateHashFailsAtThatTick) {
  const auto ticks = ticks_of<kudaku_SimStatus>(live_, "kudaku/SimStatus", 1);
  ASSERT_GT(ticks.size(), 1000u);
  const std::uint64_t target = ticks[ticks.size() * 2 / 3];
  const std::string out = dir_ + "/altered-hash.mcap";
  const int changed = rewrite(live_, out, [&](const std::string& topic, std::vector<uint8_t>& b) {
    if (topic != "kudaku/SimStatus") return false;
    kudaku::dds::Sample<kudaku_SimStatus> s;
    std::string error;
    if (!kudaku::dds::decode(b, s, error) || s->generation != 1 || s->tick != target) return false;
    const std::uint64_t h = s->state_hash, altered = h ^ 0x10;
    return replace_u64(b, &h, &altered);
  });
  ASSERT_GE(changed, 1);
  const VerifyRun r = run_verify(dir_, out);
  EXPECT_EQ(r.exit_code, 4) << r.output;
  EXPECT_EQ(r.json.value("result", ""), "mismatch") << r.output;
  EXPECT_EQ(r.json.value("first_difference_tick", std::uint64_t{0}), target) << r.output;
}

TEST_F(VerifyE2E, AlteredToolInputFailsAtThatTick) {
  const auto status_ticks = ticks_of<kudaku_SimStatus>(live_, "kudaku/SimStatus", 1);
  ASSERT_GT(status_ticks.size(), 1000u);
  const std::uint64_t target = status_ticks[status_ticks.size() / 2];
  const std::string out = dir_ + "/altered-input.mcap";
  const int changed = rewrite(live_, out, [&](const std::string& topic, std::vector<uint8_t>& b) {
    if (topic != "kudaku/ToolInput") return false;
    kudaku::dds::Sample<kudaku_ToolInput> s;
    std::string error;
    if (!kudaku::dds::decode(b, s, error) || s->generation != 1 || s->tick != target) return false;
    const double z = s->position[2], moved = z + 1e-6;  // one micrometre
    return replace_u64(b, &z, &moved);
  });
  ASSERT_EQ(changed, 1);
  const VerifyRun r = run_verify(dir_, out);
  EXPECT_EQ(r.exit_code, 4) << r.output;
  EXPECT_EQ(r.json.value("first_difference_tick", std::uint64_t{0}), target) << r.output;
}

TEST_F(VerifyE2E, CutFileVerifiesItsCompleteRecords) {
  const std::string cut = dir_ + "/cut.mcap";
  fs::copy_file(live_, cut, fs::copy_options::overwrite_existing);
  fs::resize_file(cut, fs::file_size(live_) * 6 / 10);
  const VerifyRun full = run_verify(dir_, live_);
  const VerifyRun r = run_verify(dir_, cut);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(r.json.value("truncated_file", false)) << r.output;
  EXPECT_GT(r.json.value("ticks_compared", 0), 0) << r.output;
  EXPECT_LT(r.json.value("ticks_compared", 0), full.json.value("ticks_compared", 0)) << r.output;
}

// The same session as the parts of a split recording (lz4 chunks, a part every 0.5 s of log
// time): given by its -o name, or as the list of its parts, it verifies as one session, with the
// same ticks compared; without its first part (which holds the SceneInfo) it is not a
// verifiable recording, and the error says which part is missing.
TEST_F(VerifyE2E, SplitRecordingVerifiesAsOneSession) {
  const std::string base = dir_ + "/split.mcap";
  kudaku::recorder::mcap::WriterOptions o;
  o.compression = kudaku::mcap::Compression::kLz4;
  o.split_duration_ns = 500'000'000;
  o.chunk_size = 64 << 10;
  rewrite(live_, base, [](const std::string&, std::vector<uint8_t>&) { return false; }, o);
  const auto parts = kudaku::mcap::session_files(base);
  ASSERT_GE(parts.size(), 4u);
  const VerifyRun full = run_verify(dir_, live_);
  const VerifyRun r = run_verify(dir_, base);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.json.value("files", 0u), parts.size()) << r.output;
  EXPECT_EQ(r.json.value("ticks_compared", 0), full.json.value("ticks_compared", -1)) << r.output;

  std::vector<std::string> args = {KUDAKU_SIM_BIN, "--verify"};
  args.insert(args.end(), parts.rbegin(), parts.rend());  // any order
  args.insert(args.end(), {"--json", dir_ + "/parts.json"});
  Child listed(args, dir_ + "/parts.out");
  EXPECT_EQ(listed.wait(120), 0) << slurp(dir_ + "/parts.out");
  const auto j = nlohmann::json::parse(slurp(dir_ + "/parts.json"), nullptr, false);
  EXPECT_EQ(j.value("ticks_compared", 0), full.json.value("ticks_compared", -1));

  args = {KUDAKU_SIM_BIN, "--verify"};
  args.insert(args.end(), parts.begin() + 1, parts.end());
  Child gap(args, dir_ + "/gap.out");
  EXPECT_EQ(gap.wait(120), 2) << slurp(dir_ + "/gap.out");
  EXPECT_NE(slurp(dir_ + "/gap.out").find("part 0 of the split recording"), std::string::npos)
      << slurp(dir_ + "/gap.out");
}

TEST_F(VerifyE2E, RecordingStartedMidGenerationIsNotVerifiable) {
  const VerifyRun r = run_verify(dir_, late_);
  EXPECT_EQ(r.exit_code, 5) << r.output;
  EXPECT_EQ(r.json.value("result", ""), "incomplete") << r.output;
  EXPECT_NE(r.output.find("--reset"), std::string::npos) << r.output;
}

TEST_F(VerifyE2E, NotARecordingIsAFileError) {
  const std::string junk = dir_ + "/junk.mcap";
  std::ofstream(junk) << "not an mcap file";
  const VerifyRun r = run_verify(dir_, junk);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(junk), std::string::npos) << r.output;
}

// Verify from any point: a second live session (domain 186) with a WorldSnapshot every 0.5 s.
// One recorder asks for a snapshot when it starts (kudaku-record --snapshot), another starts
// later without asking; neither holds the generation's tick 0, and both verify from their first
// snapshot on. kudaku-sim --from-snapshot starts the scene from one; a damaged snapshot is refused
// by both with the file, the field and the value.
class VerifyFromSnapshot : public ::testing::Test {
 protected:
  static constexpr int kSnapshotDomain = 186;  // issue 14's range, 184-189
  static inline std::string dir_, asked_, periodic_, setup_error_;
  static inline std::uint64_t asked_tick_ = 0;

  static std::vector<std::string> dds() {
    return {"--domain", std::to_string(kSnapshotDomain), "--dds-config",
            kSrc + "/config/cyclonedds.xml"};
  }

  static void SetUpTestSuite() {
    dir_ = (fs::temp_directory_path() / ("kudaku-verify-snap-" + std::to_string(::getpid()))).string();
    fs::create_directories(dir_);
    asked_ = dir_ + "/asked.mcap";
    periodic_ = dir_ + "/periodic.mcap";
    std::vector<std::string> server = {KUDAKU_SERVER_BIN, "-c", kSrc + "/config/server.yaml",
                                       "--scene", kSrc + "/config/scenes/poke.yaml", "--set",
                                       "snapshot_every=0.5"};
    for (auto& a : dds()) server.push_back(a);
    Child srv(server, dir_ + "/server.log");
    // The recordings must not hold tick 1 (else they verify from tick 0): the loop runs for a
    // moment before the first recorder is even started.
    const auto up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (slurp(dir_ + "/server.log").find("running: domain") == std::string::npos) {
      if (std::chrono::steady_clock::now() > up || !srv.running()) {
        setup_error_ = "kudaku-server did not start: " + slurp(dir_ + "/server.log");
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));

    std::vector<std::string> rec = {KUDAKU_RECORD_BIN, "--snapshot", "-q", "--duration", "5",
                                    "-o", asked_};
    for (auto& a : dds()) rec.push_back(a);
    Child asked(rec, dir_ + "/asked.out", dir_ + "/asked.err");
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    std::string err;
    while ((err = slurp(dir_ + "/asked.err")).find("server snapshot") == std::string::npos) {
      if (std::chrono::steady_clock::now() > until || !asked.running()) {
        setup_error_ = "kudaku-record --snapshot got no snapshot: " + err + "\nserver: " +
                       slurp(dir_ + "/server.log");
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    const std::size_t at = err.find("from tick ");
    if (at != std::string::npos) asked_tick_ = std::stoull(err.substr(at + 10));
    // The server has run for a while: this recorder starts mid-generation for certain.
    std::vector<std::string> late = {KUDAKU_RECORD_BIN, "-q", "--duration", "4", "-o", periodic_};
    for (auto& a : dds()) late.push_back(a);
    Child periodic(late, dir_ + "/periodic.out");
    std::vector<std::string> tool = {KUDAKU_TOOL_BIN, "--tool-id", "1", "--duration", "4.5", "-q"};
    for (auto& a : dds()) tool.push_back(a);
    for (const char* a : {"poke", "--start", "0.0021", "-0.0013", "0.07", "--target", "0.0021",
                          "-0.0013", "0.049", "--depth", "0.005", "--speed", "0.03", "--dwell",
                          "0.3", "--repeat", "4"})
      tool.emplace_back(a);
    Child t(tool, dir_ + "/tool.out");
    if (t.wait(30) != 0) setup_error_ = "kudaku-tool failed: " + slurp(dir_ + "/tool.out");
    if (asked.wait(30) != 0) setup_error_ += "kudaku-record --snapshot failed: " + slurp(dir_ + "/asked.err");
    if (periodic.wait(30) != 0) setup_error_ += "the late kudaku-record failed";
  }

  static void TearDownTestSuite() {
    if (!::testing::Test::HasFailure()) fs::remove_all(dir_);
  }

  void SetUp() override { ASSERT_TRUE(setup_error_.empty()) << setup_error_; }

  // The generation-0 verification of a run.
  static nlohmann::json generation0(const VerifyRun& r) {
    for (const auto& g : r.json["generations"])
      if (g.value("generation", 1) == 0) return g;
    return {};
  }
};

TEST_F(VerifyFromSnapshot, ARecordingStartedMidGenerationVerifiesFromTheRequestedSnapshot) {
  ASSERT_GT(asked_tick_, 1u);
  const VerifyRun r = run_verify(dir_, asked_);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json g = generation0(r);
  EXPECT_EQ(g.value("result", ""), "match") << r.output;
  EXPECT_TRUE(g.value("from_snapshot", false)) << r.output;
  // The requested one is in the recording; verification starts from it, or from a periodic one
  // (snapshot_every 0.5 s): after it, had the requested one's next input been missed, or before
  // it, when the recorder matched just before a periodic snapshot was written and its own request
  // was served later (seen on a loaded machine: the periodic snapshot of tick 500, the requested
  // one of tick 701). Either way not from tick 0, which the recording does not hold.
  const auto snaps = ticks_of<kudaku_WorldSnapshot>(asked_, "kudaku/WorldSnapshot", 0);
  EXPECT_NE(std::find(snaps.begin(), snaps.end(), asked_tick_), snaps.end()) << r.output;
  const std::uint64_t start = g.value("start_tick", std::uint64_t{0});
  EXPECT_GT(start, 1u) << r.output;
  EXPECT_NE(std::find(snaps.begin(), snaps.end(), start), snaps.end())
      << "start tick " << start << " is not a snapshot's: " << r.output;
  EXPECT_GT(g.value("ticks_compared", 0), 1000) << r.output;
  EXPECT_GE(g.value("snapshots", 0), 2) << r.output;  // the requested one and periodic ones
  EXPECT_NE(r.output.find("from the WorldSnapshot of tick"), std::string::npos) << r.output;
}

TEST_F(VerifyFromSnapshot, ALateRecordingVerifiesFromItsFirstPeriodicSnapshot) {
  const VerifyRun r = run_verify(dir_, periodic_);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json g = generation0(r);
  EXPECT_EQ(g.value("result", ""), "match") << r.output;
  EXPECT_TRUE(g.value("from_snapshot", false)) << r.output;
  EXPECT_GT(g.value("start_tick", std::uint64_t{0}), asked_tick_) << r.output;
  EXPECT_GT(g.value("ticks_compared", 0), 500) << r.output;
}

TEST_F(VerifyFromSnapshot, SimStartsFromASnapshotWithItsExactState) {
  const std::string json = dir_ + "/from.json";
  Child sim({KUDAKU_SIM_BIN, "--from-snapshot", periodic_, "--duration", "0.1", "--json", json},
            dir_ + "/from.out");
  ASSERT_EQ(sim.wait(120), 0) << slurp(dir_ + "/from.out");
  const nlohmann::json j = nlohmann::json::parse(slurp(json));
  const std::uint64_t tick = j["from_snapshot"].value("tick", std::uint64_t{0});
  EXPECT_GT(tick, 0u);
  EXPECT_EQ(j.value("start_tick", std::uint64_t{0}), tick);
  EXPECT_EQ(j.value("steps", 0), 100);
  EXPECT_NE(slurp(dir_ + "/from.out").find("as recorded"), std::string::npos);

  // --from-tick picks another one; a tick with no snapshot lists those there are.
  const auto ticks = ticks_of<kudaku_WorldSnapshot>(periodic_, "kudaku/WorldSnapshot", 0);
  ASSERT_GE(ticks.size(), 2u);
  EXPECT_EQ(ticks.front(), tick);
  Child second({KUDAKU_SIM_BIN, "--from-snapshot", periodic_, "--from-tick",
                std::to_string(ticks[1]), "--duration", "0.01", "-q"},
               dir_ + "/second.out");
  EXPECT_EQ(second.wait(120), 0) << slurp(dir_ + "/second.out");
  Child none({KUDAKU_SIM_BIN, "--from-snapshot", periodic_, "--from-tick", "7", "-q"},
             dir_ + "/none.out");
  EXPECT_EQ(none.wait(120), 2);
  EXPECT_NE(slurp(dir_ + "/none.out").find("no WorldSnapshot of tick 7"), std::string::npos)
      << slurp(dir_ + "/none.out");
  EXPECT_NE(slurp(dir_ + "/none.out").find(std::to_string(tick) + " (generation 0)"),
            std::string::npos) << slurp(dir_ + "/none.out");
}

// One position of the first snapshot changed by one bit: verify and --from-snapshot refuse the
// file, naming it, the message and why.
TEST_F(VerifyFromSnapshot, ADamagedSnapshotIsRefusedWithTheFileAndTheReason) {
  const std::string out = dir_ + "/damaged.mcap";
  bool done = false;
  const int changed = rewrite(periodic_, out, [&](const std::string& topic, std::vector<uint8_t>& b) {
    if (topic != "kudaku/WorldSnapshot" || done) return false;
    kudaku::dds::Sample<kudaku_WorldSnapshot> s;
    std::string error;
    if (!kudaku::dds::decode(b, s, error)) return false;
    for (std::uint32_t i = 0; i < s->fields._length; ++i) {
      const kudaku_StateFieldValues& f = s->fields._buffer[i];
      if (std::string(f.name) != "position_m" || f.f64._length < 40) continue;
      const double v = f.f64._buffer[37];
      double w = v;
      std::uint64_t bits;
      std::memcpy(&bits, &w, 8);
      bits ^= 1;  // the last bit of one coordinate
      std::memcpy(&w, &bits, 8);
      done = replace_u64(b, &v, &w);
      return done;
    }
    return false;
  });
  ASSERT_EQ(changed, 1);
  const VerifyRun r = run_verify(dir_, out);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  for (const char* x : {"damaged.mcap", "kudaku/WorldSnapshot message at log time", "damaged", "hash"})
    EXPECT_NE(r.output.find(x), std::string::npos) << x << " in: " << r.output;
  Child sim({KUDAKU_SIM_BIN, "--from-snapshot", out, "-q"}, dir_ + "/damaged.out");
  EXPECT_EQ(sim.wait(120), 2);
  EXPECT_NE(slurp(dir_ + "/damaged.out").find("damaged"), std::string::npos) << slurp(dir_ + "/damaged.out");
}

// A ToolInput lost in the middle (removed from a copy, between two snapshots): the ticks from it
// to the next snapshot cannot be re-simulated; verification resumes from that snapshot, says so,
// and matches. Without a snapshot after the gap it ends there, incomplete.
TEST_F(VerifyFromSnapshot, AGapInTheToolInputIsBridgedByTheNextSnapshot) {
  const auto snaps = ticks_of<kudaku_WorldSnapshot>(periodic_, "kudaku/WorldSnapshot", 0);
  ASSERT_GE(snaps.size(), 2u);
  const std::uint64_t gap = snaps[0] + 100;
  ASSERT_LT(gap, snaps[1]);
  auto drop_input = [&](const std::string& topic, std::vector<uint8_t>& b, bool later_snapshots) {
    if (topic == "kudaku/WorldSnapshot" && later_snapshots) {
      kudaku::dds::Sample<kudaku_WorldSnapshot> s;
      std::string error;
      if (kudaku::dds::decode(b, s, error) && s->tick > snaps[0]) {
        b.clear();
        return true;
      }
      return false;
    }
    if (topic != "kudaku/ToolInput") return false;
    kudaku::dds::Sample<kudaku_ToolInput> s;
    std::string error;
    if (!kudaku::dds::decode(b, s, error) || s->tick != gap) return false;
    b.clear();
    return true;
  };
  const std::string out = dir_ + "/gap.mcap";
  ASSERT_EQ(rewrite(periodic_, out, [&](const std::string& t, std::vector<uint8_t>& b) {
              return drop_input(t, b, false);
            }),
            1);
  const VerifyRun r = run_verify(dir_, out);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json g = generation0(r);
  EXPECT_EQ(g.value("result", ""), "match") << r.output;
  ASSERT_EQ(g["gaps"].size(), 1u) << r.output;
  EXPECT_EQ(g["gaps"][0][0].get<std::uint64_t>(), gap) << r.output;
  EXPECT_EQ(g["gaps"][0][1].get<std::uint64_t>(), snaps[1]) << r.output;
  EXPECT_EQ(g.value("ticks_skipped", std::uint64_t{0}), snaps[1] - gap) << r.output;
  EXPECT_NE(r.output.find("resumed from the WorldSnapshot of tick " + std::to_string(snaps[1])),
            std::string::npos) << r.output;

  const std::string cut = dir_ + "/gap-no-snapshot.mcap";
  rewrite(periodic_, cut, [&](const std::string& t, std::vector<uint8_t>& b) {
    return drop_input(t, b, true);
  });
  const VerifyRun c = run_verify(dir_, cut);
  EXPECT_EQ(c.exit_code, 5) << c.output;
  EXPECT_NE(c.output.find("for tick " + std::to_string(gap)), std::string::npos) << c.output;
}

// A mesh scene (docs/scenes.md, "Meshes"): the server pins the mesh file's hash in SceneInfo's
// overrides, so the recording names the file (in the scene's text) and its content; the session
// verifies while the file is unchanged, and a verify against a changed file says so (domain 51).
TEST(VerifyMesh, AMeshSessionVerifiesAndAChangedMeshFileIsReported) {
  const std::string dir = (fs::temp_directory_path() / ("kudaku-verify-mesh-" + std::to_string(::getpid()))).string();
  fs::create_directories(dir + "/meshes");
  fs::copy_file(kSrc + "/config/scenes/meshes/rock.ply", dir + "/meshes/rock.ply");
  fs::copy_file(kSrc + "/config/scenes/rock.yaml", dir + "/rock.yaml");
  const std::vector<std::string> dds = {"--domain", "51", "--dds-config", kSrc + "/config/cyclonedds.xml"};
  const std::string file = dir + "/mesh.mcap";
  {
    std::vector<std::string> server = {KUDAKU_SERVER_BIN, "-c", kSrc + "/config/server.yaml", "--scene",
                                       dir + "/rock.yaml"};
    server.insert(server.end(), dds.begin(), dds.end());
    Child srv(server, dir + "/server.log");
    std::vector<std::string> rec = {KUDAKU_RECORD_BIN, "--reset", "-q", "--duration", "2", "-o", file};
    rec.insert(rec.end(), dds.begin(), dds.end());
    Child recorder(rec, dir + "/record.out", dir + "/record.err");
    ASSERT_EQ(recorder.wait(60), 0) << slurp(dir + "/record.err") << "\nserver: " << slurp(dir + "/server.log");
  }
  VerifyRun r = run_verify(dir, file);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find(": match: all"), std::string::npos) << r.output;
  // The mesh file's bytes changed (a leading zero added to the first coordinate: the same mesh,
  // other bytes): not the recorded content, refused as such, naming the key, file and hashes.
  std::string text = slurp(dir + "/meshes/rock.ply");
  const auto at = text.find("end_header\n") + 11;
  text.insert(at, "0");  // "0.000000 ..." -> "00.000000 ...": the same vertex, other bytes
  std::ofstream(dir + "/meshes/rock.ply", std::ios::binary | std::ios::trunc) << text;
  r = run_verify(dir, file);
  std::printf("%s", r.output.c_str());
  EXPECT_EQ(r.exit_code, 4) << r.output;
  EXPECT_NE(r.output.find("a mesh file of the recorded scene changed since it was recorded"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("bodies[0].shape.mesh.hash"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("meshes/rock.ply has hash"), std::string::npos) << r.output;
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
