// kudaku-bridge end to end: kudaku-server (poke.yaml, config/server.yaml) with kudaku-tool
// poking the block over loopback DDS, kudaku-bridge on a free loopback port, and clients
// written with Foxglove's own libraries (check_bridge.cjs: @foxglove/ws-protocol over `ws`,
// Foxglove's OMG IDL decoder and published schemas): one that subscribes to everything and
// decodes it, one that sends what it must not, and one that stops reading while another reads.
#include "test_files.hpp"
#include "child_process.hpp"
#include "node_packages.hpp"

#include <gtest/gtest.h>
#include <signal.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>

namespace kudaku::bridge::test {
namespace {

using kudaku::test::slurp;

namespace fs = std::filesystem;
using ::kudaku::test::Child;

// Loopback domain ids of tests/bridge: 171..173 (of 170..179).
enum class TestDomain : int { kSubscribe = 171, kHostile = 172, kSlow = 173 };

std::string tmp_path(const std::string& name) {
  fs::create_directories(KUDAKU_TEST_TMP);
  return std::string(KUDAKU_TEST_TMP) + "/" + name;
}

void ensure_node() {
  ::kudaku::test::ensure_node_packages(KUDAKU_NPM, KUDAKU_NODE_PREFIX,
                                       {{"@foxglove/ws-protocol", "0.8.0"},
                                        {"ws", "8.18.3"},
                                        {"@foxglove/omgidl-parser", "1.1.0"},
                                        {"@foxglove/omgidl-serialization", "1.0.3"},
                                        {"@foxglove/schemas", "2.1.0"}});
}


// A live session: server, a tool poking for `seconds`, and the bridge with `bridge_args`.
struct Session {
  std::string name, domain, src = KUDAKU_SOURCE_DIR, cfg = src + "/config/cyclonedds.xml";
  std::unique_ptr<Child> server, tool, bridge;
  int port = 0;

  Session(const std::string& n, TestDomain d, double seconds,
          const std::vector<std::string>& bridge_args = {})
      : name(n), domain(std::to_string(static_cast<int>(d))) {
    server = std::make_unique<Child>(
        std::vector<std::string>{KUDAKU_SERVER_BIN, "-c", src + "/config/server.yaml", "--scene",
                                 src + "/config/scenes/poke.yaml", "--domain", domain,
                                 "--dds-config", cfg},
        tmp_path(name + "-server.log"));
    std::vector<std::string> b = {KUDAKU_BRIDGE_BIN, "--port", "0", "-q", "--domain", domain,
                                  "--dds-config", cfg, "--json", tmp_path(name + "-bridge.json")};
    b.insert(b.end(), bridge_args.begin(), bridge_args.end());
    // Old output would show an old port: start from nothing.
    for (const char* f : {"-bridge.json", "-bridge.out", "-bridge.err"})
      fs::remove(tmp_path(name + f));
    bridge = std::make_unique<Child>(b, tmp_path(name + "-bridge.out"),
                                     tmp_path(name + "-bridge.err"));
    tool = std::make_unique<Child>(
        std::vector<std::string>{KUDAKU_TOOL_BIN, "--tool-id", "1", "--wait-server", "20",
                                 "--duration", std::to_string(seconds), "-q", "--domain", domain,
                                 "--dds-config", cfg, "poke", "--start", "0.0021", "-0.0013",
                                 "0.07", "--target", "0.0021", "-0.0013", "0.049", "--depth",
                                 "0.005", "--speed", "0.02", "--repeat", "1000"},
        tmp_path(name + "-tool.out"));
    // The bridge prints its URL once it listens.
    const std::regex url("ws://127\\.0\\.0\\.1:([0-9]+)");
    for (int i = 0; i < 1000 && port == 0; ++i) {
      std::smatch m;
      const std::string out = slurp(tmp_path(name + "-bridge.out"));
      if (std::regex_search(out, m, url)) port = std::stoi(m[1]);
      if (port == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }

  std::string url() const { return "ws://127.0.0.1:" + std::to_string(port); }

  // Waits until the server's scene streams through the bridge (the tool is running).
  void wait_for_tool() {
    for (int i = 0; i < 1000; ++i) {
      if (slurp(tmp_path(name + "-tool.out")).find("server") != std::string::npos) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  }

  // Stops the bridge with SIGINT (its summary and JSON are written), then the rest.
  nlohmann::json stop_bridge() {
    ::kill(bridge->pid(), SIGINT);
    EXPECT_EQ(bridge->wait(30), 0) << slurp(tmp_path(name + "-bridge.err"));
    tool->stop();
    server->stop();
    const std::string json = slurp(tmp_path(name + "-bridge.json"));
    return json.empty() ? nlohmann::json::object() : nlohmann::json::parse(json);
  }
};

nlohmann::json run_client(const std::vector<std::string>& args, std::string& out) {
  std::string cmd = "NODE_PATH=" +
                    ::kudaku::test::shell_quote(std::string(KUDAKU_NODE_PREFIX) + "/node_modules") +
                    " " + KUDAKU_NODE + " " + ::kudaku::test::shell_quote(KUDAKU_CHECK_BRIDGE_JS);
  for (const auto& a : args) cmd += " " + ::kudaku::test::shell_quote(a);
  const int rc = ::kudaku::test::run_command(cmd, out);
  EXPECT_EQ(rc, 0) << out;
  const auto brace = out.find('{');
  if (rc != 0 || brace == std::string::npos) return nlohmann::json::object();
  return nlohmann::json::parse(out.substr(brace));
}

// The summary's entry of client `id` (an empty object when there is none).
nlohmann::json client(const nlohmann::json& summary, int id) {
  if (summary.contains("clients"))
    for (const auto& c : summary.at("clients"))
      if (c.value("id", 0) == id) return c;
  return nlohmann::json::object();
}

TEST(BridgeE2e, FoxgloveClientSubscribesToEveryChannelAndDecodesIt) {
  ensure_node();
  if (HasFatalFailure()) return;
  Session s("subscribe", TestDomain::kSubscribe, 20);
  ASSERT_GT(s.port, 0) << slurp(tmp_path("subscribe-bridge.err"));
  s.wait_for_tool();  // connect late: the latched topics must still arrive
  std::string out;
  const auto r = run_client({"subscribe", s.url(), "3", "30"}, out);
  std::printf("%s", out.c_str());
  // With nobody subscribed, the bridge closes its stream readers after 3 s (an idle bridge
  // costs the server no sends); the latched topics' readers stay.
  std::this_thread::sleep_for(std::chrono::milliseconds(4500));
  const auto summary = s.stop_bridge();
  for (const auto& t : summary["topics"]) {
    const std::string topic = t["topic"];
    if (topic == "kudaku/SimStatus" || topic == "kudaku/ToolFeedback" ||
        topic == "kudaku/BodyState") {
      EXPECT_GT(t.value("taken", 0), 1000 * (topic != "kudaku/BodyState")) << topic;
      EXPECT_EQ(t.value("matched_writers", -1), 0) << topic << " reader still open";
    }
    if (topic == "kudaku/BodyTopology") {
      EXPECT_EQ(t.value("matched_writers", -1), 1);
    }
  }

  EXPECT_EQ(r["definitions"].value("types", 0), 22);
  const auto& counts = r["counts"];
  for (const char* t : {"kudaku/ToolCommand", "kudaku/ToolFeedback", "kudaku/SimStatus",
                        "kudaku/ToolInput", "kudaku/SimProfile", "kudaku/LoopStats",
                        "kudaku/BodyState", "foxglove/bodies", "foxglove/tools", "foxglove/tf"})
    EXPECT_GT(counts.value(t, 0), 0) << t;
  EXPECT_EQ(r.value("bodies", 0), 2);
  // 3 s: SimStatus at the server's 1 kHz, nearly every tick; BodyState thinned from 100 Hz
  // to 30 Hz per body (between 20 and 40 a second, however loaded the machine).
  EXPECT_GT(counts.value("kudaku/SimStatus", 0), 1500);
  EXPECT_GT(counts.value("kudaku/SimStatus", 0), r.value("statusTicksSpan", 0) * 9 / 10);
  for (const auto& n : r["bodyStatesPerBody"]) {
    EXPECT_GT(n.get<int>(), 20);
    EXPECT_LT(n.get<int>(), 140);
  }
  EXPECT_GT(r.value("entitiesChecked", 0), 20);
  // The bodies as solids (the default --scene-bodies solid): both have a surface.
  EXPECT_EQ(r.value("solidEntities", 0), r.value("entitiesChecked", 0));
  EXPECT_EQ(r.value("derivedCompared", 0), counts.value("foxglove/bodies", 0) +
                                               counts.value("foxglove/tools", 0) +
                                               counts.value("foxglove/tf", 0));
  // What the bridge says it sent is what the client received; nothing dropped.
  const auto c = client(summary, 1);
  EXPECT_EQ(c.value("messages", -1), r.value("total", -2));
  EXPECT_EQ(c.value("dropped", -1), 0);
  EXPECT_EQ(c.value("refused", -1), 0);
  EXPECT_EQ(summary.value("backlog_dropped", -1), 0);
  for (const auto& t : summary["topics"]) {
    if (t["topic"] == "kudaku/BodyState") {
      EXPECT_GT(t.value("thinned", 0), 0);
    }
  }
}

TEST(BridgeE2e, HostileClientGetsAnErrorForEachBadMessageAndTheBridgeGoesOn) {
  ensure_node();
  if (HasFatalFailure()) return;
  Session s("hostile", TestDomain::kHostile, 20);
  ASSERT_GT(s.port, 0) << slurp(tmp_path("hostile-bridge.err"));
  s.wait_for_tool();
  std::string out;
  const auto r = run_client({"hostile", s.url()}, out);
  std::printf("%s", out.c_str());
  EXPECT_EQ(r["errors"].size(), 15u);
  EXPECT_EQ(r.value("oversizeCloseCode", 0), 1009);
  EXPECT_GT(r.value("receivedWhileHostile", 0), 100);
  const auto summary = s.stop_bridge();
  // The refused handshake never became a client; the hostile one, then a normal one did.
  EXPECT_EQ(client(summary, 1).value("refused", 0), 15);
  EXPECT_EQ(summary["clients"].size(), 2u);
}

TEST(BridgeE2e, AStalledClientLosesMessagesWhileAnotherKeepsEveryOne) {
  ensure_node();
  if (HasFatalFailure()) return;
  // A 64 KiB buffer per connection: the stalled client fills it within a second. The bodies
  // with their wire frame too (about 1 MiB/s): the solids alone are small enough for loopback's
  // socket buffers to take 4 s of them, and the bridge's buffer would never fill.
  Session s("slow", TestDomain::kSlow, 20,
            {"--client-buffer", "0.0625", "--scene-bodies", "both"});
  ASSERT_GT(s.port, 0) << slurp(tmp_path("slow-bridge.err"));
  s.wait_for_tool();
  std::string out;
  const auto r = run_client({"slow", s.url(), "4"}, out);
  std::printf("%s", out.c_str());
  const auto summary = s.stop_bridge();
  const auto stalled = client(summary, 1);
  const auto reading = client(summary, 2);
  EXPECT_GT(stalled.value("dropped", 0), 1000) << summary.dump(2);
  EXPECT_EQ(reading.value("dropped", -1), 0);
  // The reading client got nearly every SimStatus of its 4 s, as many as the bridge sent it.
  EXPECT_GT(r.value("readerStatuses", 0), 2000);
  EXPECT_GT(r.value("readerStatuses", 0), r.value("readerTickSpan", 0) * 9 / 10);
  EXPECT_EQ(reading.value("messages", -1), r.value("readerStatuses", -2));
  EXPECT_EQ(summary.value("backlog_dropped", -1), 0);
}

}  // namespace
}  // namespace kudaku::bridge::test
