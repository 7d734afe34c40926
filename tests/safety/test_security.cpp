// DDS Security, working (docs/safety.md, "Locking a deployment down"): identities made by
// scripts/security/make-identities.sh, config/cyclonedds-secure.xml, the real binaries. The
// device's commands are applied; a participant without an identity is never matched; a viewer
// identity cannot write ToolCommand; kudaku-tool, kudaku-record, kudaku-latency and kudaku-view
// work in it; the demo's tool resets the scene under the operator identity; and every program
// refused an entity by DDS Security (every installed one, and the driver template built from its
// installed source) says which topic, identity and permission, and exits with its documented DDS
// error code (never std::terminate).
#include "test_files.hpp"
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <algorithm>
#include <fstream>
#include <map>
#include <memory>
#include <regex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "test_domains.hpp"

namespace kudaku::test {
namespace {

using kudaku::test::slurp;

namespace fs = std::filesystem;

std::string src(const std::string& rel) { return std::string(KUDAKU_SOURCE_DIR) + "/" + rel; }
std::string tmp(const std::string& name) {
  return testing::TempDir() + "kudaku_secure_" + std::to_string(getpid()) + "_" + name;
}

// The identities, once per test program; the environment every secure process gets.
class Secure : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = tmp("identities");
    const std::string cmd = "bash " + src("scripts/security/make-identities.sh") + " " + dir_ + " > " +
                            dir_ + ".log 2>&1";
    ok_ = std::system(cmd.c_str()) == 0;
    // "denied": the viewer's certificate with signed permissions that allow joining the domain
    // and nothing else (a subscription to a topic that does not exist), so every entity of
    // every program is refused.
    const std::string denied =
        "cd " + dir_ + " && cp viewer.pem denied.pem && cp viewer_key.pem denied_key.pem && "
        "sed -e 's/kudaku_viewer/kudaku_denied/' -e 's#<topic>kudaku/[*]</topic>#<topic>kudaku/NoSuchTopic</topic>#' "
        "permissions_viewer.xml > permissions_denied.xml && "
        "grep -q kudaku/NoSuchTopic permissions_denied.xml && "
        "openssl smime -sign -in permissions_denied.xml -text -out permissions_denied.p7s "
        "-signer permissions_ca.pem -inkey permissions_ca_key.pem >> " + dir_ + ".log 2>&1";
    ok_ = ok_ && std::system(denied.c_str()) == 0;
    ::setenv("KUDAKU_SECURITY_DIR", dir_.c_str(), 1);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  void SetUp() override { ASSERT_TRUE(ok_) << slurp(dir_ + ".log"); }

  // argv under `identity`: the identity goes in through the environment (env runs it).
  static std::vector<std::string> as(const std::string& identity, std::vector<std::string> argv) {
    argv.insert(argv.begin(), {"/usr/bin/env", "KUDAKU_IDENTITY=" + identity});
    return argv;
  }
  static std::string secure_xml() { return src("config/cyclonedds-secure.xml"); }
  static std::unique_ptr<Child> server(int domain, const std::string& out) {
    return std::make_unique<Child>(
        as("server", {KUDAKU_SERVER_BIN, "--config", src("config/server.yaml"), "--domain",
                      std::to_string(domain), "--dds-config", secure_xml(), "--log-level", "info"}),
        out);
  }
  // SIGTERM and the server's shutdown summary.
  static std::string stop(std::unique_ptr<Child>& c, const std::string& out) {
    c->stop();
    return slurp(out);
  }
  static inline std::string dir_;
  static inline bool ok_ = false;
};

TEST_F(Secure, TheDevicesCommandsAreAppliedAndTheClientsWork) {
  const int domain = id(Domain::kSecureApplied);
  const std::string out = tmp("server.txt");
  auto srv = server(domain, out);
  // A recorder (viewer identity) over the whole session.
  const std::string mcap = tmp("secure.mcap"), rec_out = tmp("record.txt");
  Child recorder(as("viewer", {KUDAKU_RECORD_BIN, "--domain", std::to_string(domain), "--dds-config",
                               secure_xml(), "-q", "-o", mcap, "--duration", "14"}),
                 rec_out);
  // kudaku-tool (device identity) presses into the block.
  const std::string tool_json = tmp("tool.json"), tool_out = tmp("tool.txt");
  Child tool(as("device", {KUDAKU_TOOL_BIN, "--tool-id", "1", "--domain", std::to_string(domain), "--dds-config",
                           secure_xml(), "--wait-server", "30", "--json", tool_json, "-q", "press",
                           "--hold", "2"}),
             tool_out);
  ASSERT_EQ(tool.wait(90), 0) << slurp(tool_out) << slurp(out);
  const nlohmann::json t = nlohmann::json::parse(slurp(tool_json));
  EXPECT_GT(t["feedback"]["received"].get<std::uint64_t>(), 2000u);
  EXPECT_GT(t["feedback"]["last_applied_seq"].get<std::uint64_t>(), 1000u);  // applied
  EXPECT_GT(t["force_N"]["max"].get<double>(), 0.02);                          // and felt
  EXPECT_LT(t["feedback"]["not_ours"].get<std::uint64_t>(), 1000u);
  // kudaku-latency (device identity) after it.
  const std::string lat_json = tmp("latency.json"), lat_out = tmp("latency.txt");
  Child latency(as("device", {KUDAKU_LATENCY_BIN, "--domain", std::to_string(domain), "--dds-config", secure_xml(),
                              "--duration", "2", "--warmup", "1", "--wait-server", "30", "--json", lat_json, "-q"}),
                lat_out);
  ASSERT_EQ(latency.wait(90), 0) << slurp(lat_out);
  const nlohmann::json l = nlohmann::json::parse(slurp(lat_json));
  EXPECT_GT(l["latency_us"]["count"].get<std::uint64_t>(), 500u);
  EXPECT_EQ(l["feedback"]["not_ours"], 0);
  // kudaku-view (viewer identity) draws the scene under Xvfb, when there is one.
  if (fs::exists(KUDAKU_XVFB)) {
    const std::string display = ":" + std::to_string(170 + getpid() % 50);
    Child xvfb({KUDAKU_XVFB, display, "-screen", "0", "800x600x24", "-nolisten", "tcp"}, tmp("xvfb.txt"));
    std::this_thread::sleep_for(std::chrono::seconds(2));
    const std::string png = tmp("view.png"), view_out = tmp("view.txt");
    Child view(as("viewer", {KUDAKU_VIEW_BIN, "--domain", std::to_string(domain), "--dds-config", secure_xml(),
                             "--screenshot", png, "--after", "3"}),
               view_out, "", display);
    EXPECT_EQ(view.wait(60), 0) << slurp(view_out);
    EXPECT_GT(fs::exists(png) ? fs::file_size(png) : 0, 1000u) << slurp(view_out);
  }
  EXPECT_EQ(recorder.wait(60), 0) << slurp(rec_out);
  EXPECT_GT(fs::exists(mcap) ? fs::file_size(mcap) : 0, 100000u) << slurp(rec_out);
  const std::string summary = stop(srv, out);
  // kudaku-tool, then kudaku-latency claim the tool; on a loaded machine a gap in a device's
  // commands longer than the watchdog releases the tool and its next command claims it again.
  std::smatch m;
  ASSERT_TRUE(std::regex_search(summary, m, std::regex(R"(claims (\d+), jumps \d+, watchdog events (\d+))")))
      << summary;
  const int claims = std::stoi(m[1]), watchdog_events = std::stoi(m[2]);
  EXPECT_GE(claims, 2) << summary;
  EXPECT_LE(claims, 2 + watchdog_events) << summary;
}

TEST_F(Secure, AParticipantWithoutAnIdentityIsNeverMatched) {
  const int domain = id(Domain::kSecureNoIdentity);
  const std::string out = tmp("noid_server.txt");
  auto srv = server(domain, out);
  std::this_thread::sleep_for(std::chrono::seconds(2));
  // The plain loopback configuration: no identity. It sends engaged commands for 5 s.
  const std::string csv = tmp("noid.csv"), probe_out = tmp("noid_probe.txt");
  Child probe({KUDAKU_DEVICE_PROBE_BIN, "--domain", std::to_string(domain), "--dds-config", src("config/cyclonedds.xml"),
               "--pose", "0.0021,-0.0013,0.055", "--duration", "5", "--csv", csv},
              probe_out);
  ASSERT_EQ(probe.wait(60), 0) << slurp(probe_out);
  const std::string rows = slurp(csv);
  EXPECT_EQ(std::count(rows.begin(), rows.end(), '\n'), 1) << "it received feedback: " << rows.substr(0, 300);
  const std::string summary = stop(srv, out);
  EXPECT_NE(summary.find("claims 0"), std::string::npos) << summary;
  EXPECT_NE(summary.find("rejected commands 0"), std::string::npos) << summary;
}

TEST_F(Secure, AViewerIdentityThatWritesToolCommandIsRefused) {
  const int domain = id(Domain::kSecureViewerWrites);
  const std::string out = tmp("viewer_server.txt");
  auto srv = server(domain, out);
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const std::string probe_out = tmp("viewer_probe.txt");
  Child probe(as("viewer", {KUDAKU_DEVICE_PROBE_BIN, "--domain", std::to_string(domain), "--dds-config", secure_xml(),
                            "--pose", "0.0021,-0.0013,0.055", "--duration", "3"}),
              probe_out);
  EXPECT_EQ(probe.wait(60), 3) << slurp(probe_out);
  EXPECT_NE(slurp(probe_out).find("Not Allowed By Security"), std::string::npos) << slurp(probe_out);
  const std::string summary = stop(srv, out);
  EXPECT_NE(summary.find("claims 0"), std::string::npos) << summary;
}

// The demo's tool (scripts/demo.sh --secure): the device identity for its commands, the operator
// identity for its resets between pokes (--control-identity operator). The pokes are felt and the
// pause between them resets the scene.
TEST_F(Secure, TheDemosToolResetsTheSceneUnderTheOperatorIdentity) {
  const int domain = id(SecureDomain::kDemoTool);
  const std::string out = tmp("demo_server.txt");
  auto srv = std::make_unique<Child>(
      as("server", {KUDAKU_SERVER_BIN, "--config", src("config/server.yaml"), "--scene",
                    src("config/scenes/demo.yaml"), "--domain", std::to_string(domain), "--dds-config",
                    secure_xml(), "--log-level", "info"}),
      out);
  const std::string tool_out = tmp("demo_tool.txt"), tool_json = tmp("demo_tool.json"),
                    png = tmp("demo_force_depth.png");
  Child tool(as("device", {KUDAKU_TOOL_BIN, "--domain", std::to_string(domain), "--dds-config", secure_xml(),
                           "--tool-id", "1", "--wait-server", "30", "--hand", "stiff", "--reset-between",
                           "--control-identity", "operator", "--force-depth", png, "--json", tool_json,
                           "poke", "--start", "0.0021", "-0.0013", "0.062", "--target", "0.0021", "-0.0013",
                           "0.059", "--depth", "0.015", "--speed", "0.01", "--dwell", "0.3", "--pause", "1.0",
                           "--repeat", "2"}),
             tool_out);
  ASSERT_EQ(tool.wait(120), 0) << slurp(tool_out) << slurp(out);
  const std::string t = slurp(tool_out);
  EXPECT_EQ(t.find("refused"), std::string::npos) << t;
  EXPECT_EQ(t.find("failed"), std::string::npos) << t;
  EXPECT_NE(t.find("kudaku-tool: tool 1, poke"), std::string::npos) << t;  // the summary
  EXPECT_GT(fs::exists(png) ? fs::file_size(png) : 0, 1000u) << t;            // and its PNG
  const nlohmann::json j = nlohmann::json::parse(slurp(tool_json));
  EXPECT_GT(j["force_N"]["max"].get<double>(), 0.5) << t;  // the block resisted
  const std::string summary = stop(srv, out);
  // Each pause reset the scene (generation 0 at the start, one more per reset), asked by the
  // tool's control client and carried out.
  std::smatch m;
  ASSERT_TRUE(std::regex_search(summary, m, std::regex(R"(generation (\d+)\))"))) << summary;
  EXPECT_GE(std::stoi(m[1]), 1) << summary;
  EXPECT_TRUE(std::regex_search(summary, std::regex(R"(control from tool-[^:]+: request \d+: reset)"))) << summary;
  EXPECT_EQ(summary.find("refused"), std::string::npos) << summary;
}

// The issue's abort: the device identity may not write SimControlRequest. kudaku-tool says so,
// by topic, identity and permission, and exits with its DDS error code 2, with no thread left.
TEST_F(Secure, ADeviceIdentityThatAsksForResetsIsRefusedByNameAndExitsCleanly) {
  const int domain = id(SecureDomain::kDeviceResets);
  const std::string tool_out = tmp("device_resets.txt");
  Child tool(as("device", {KUDAKU_TOOL_BIN, "--domain", std::to_string(domain), "--dds-config", secure_xml(),
                           "--tool-id", "1", "--wait-server", "0", "--hand", "stiff", "--reset-between",
                           "poke", "--repeat", "1"}),
             tool_out);
  EXPECT_EQ(tool.wait(60), 2) << slurp(tool_out);
  const std::string t = slurp(tool_out);
  EXPECT_TRUE(std::regex_search(t, std::regex(R"(dds_create_(topic|writer)\(kudaku/SimControlRequest\): Not Allowed By Security)")))
      << t;
  EXPECT_TRUE(std::regex_search(
      t, std::regex(R"(the identity 'device' may not publish (or subscribe to )?kudaku/SimControlRequest)")))
      << t;
  EXPECT_NE(t.find("permissions_device.p7s"), std::string::npos) << t;
  EXPECT_EQ(t.find("terminate"), std::string::npos) << t;
}

// Every program, under an identity that may join the domain and do nothing else: the first
// entity it makes is refused; it names the topic, the identity and the permission, and exits
// with its documented DDS error code.
struct RefusalCase {
  const char* name;
  SecureDomain domain;
  int exit_code;
};

class SecureRefusal : public Secure, public ::testing::WithParamInterface<RefusalCase> {
 protected:
  std::vector<std::string> argv_of(const std::string& program, int domain) {
    const std::string d = std::to_string(domain), x = secure_xml();
    if (program == "kudaku-server")
      return {KUDAKU_SERVER_BIN, "--config", src("config/server.yaml"), "--domain", d, "--dds-config", x};
    if (program == "kudaku-tool")
      return {KUDAKU_TOOL_BIN, "--domain", d, "--dds-config", x, "--wait-server", "1", "-q", "hold"};
    if (program == "kudaku-view")
      return {KUDAKU_VIEW_BIN, "--domain", d, "--dds-config", x, "--screenshot", tmp("denied.png"), "--after", "1"};
    if (program == "kudaku-record")
      return {KUDAKU_RECORD_BIN, "--domain", d, "--dds-config", x, "-q", "-o", tmp("denied.mcap"), "--duration", "1"};
    if (program == "kudaku-replay") return {KUDAKU_REPLAY_BIN, recording(domain), "--domain", d, "--dds-config", x};
    if (program == "kudaku-latency")
      return {KUDAKU_LATENCY_BIN, "--domain", d, "--dds-config", x, "--duration", "1", "--wait-server", "1", "-q"};
    if (program == "kudaku-bridge")
      return {KUDAKU_BRIDGE_BIN, "--port", "0", "--domain", d, "--dds-config", x, "--duration", "1"};
    if (program == "kudaku-snapshot")
      return {KUDAKU_SNAPSHOT_BIN, "--out", tmp("denied_shots"), "--count", "1", "--domain", d, "--dds-config", x};
    // The template's driver.cpp, built in the tree (tests/safety/CMakeLists.txt).
    if (program == "kudaku-driver-template")
      return {KUDAKU_DRIVER_TEMPLATE_BIN, "--domain", d, "--dds-config", x, "--duration", "1", "--wait-server", "1"};
    ADD_FAILURE() << "no arguments for " << program;
    return {};
  }
  // A plain recording of a plain server for kudaku-replay to replay.
  std::string recording(int domain) {
    const std::string mcap = tmp("plain.mcap"), plain = src("config/cyclonedds.xml");
    Child srv({KUDAKU_SERVER_BIN, "--config", src("config/server.yaml"), "--domain", std::to_string(domain),
               "--dds-config", plain, "--log-level", "warn"},
              tmp("plain_server.txt"));
    Child rec({KUDAKU_RECORD_BIN, "--domain", std::to_string(domain), "--dds-config", plain, "-q", "-o", mcap,
               "--duration", "3"},
              tmp("plain_record.txt"));
    EXPECT_EQ(rec.wait(60), 0) << slurp(tmp("plain_record.txt"));
    return mcap;
  }
};

TEST_P(SecureRefusal, NamesTheTopicTheIdentityAndThePermissionAndExitsWithTheDdsErrorCode) {
  const RefusalCase& c = GetParam();
  const std::string out = tmp(std::string("refused_") + c.name + ".txt");
  Child p(as("denied", argv_of(c.name, id(c.domain))), out);
  const int rc = p.wait(90);
  const std::string text = slurp(out);
  EXPECT_EQ(rc, c.exit_code) << text;
  EXPECT_NE(text.find("Not Allowed By Security"), std::string::npos) << text;
  EXPECT_TRUE(std::regex_search(text, std::regex(R"(the identity 'denied' may not (publish|subscribe to|publish or subscribe to) kudaku/\w+)")))
      << text;
  EXPECT_NE(text.find("permissions_denied.p7s"), std::string::npos) << text;
  EXPECT_EQ(text.find("terminate"), std::string::npos) << text;
}

INSTANTIATE_TEST_SUITE_P(
    EveryProgram, SecureRefusal,
    ::testing::Values(RefusalCase{"kudaku-server", SecureDomain::kRefusedServer, 3},
                      RefusalCase{"kudaku-tool", SecureDomain::kRefusedTool, 2},
                      RefusalCase{"kudaku-view", SecureDomain::kRefusedView, 2},
                      RefusalCase{"kudaku-record", SecureDomain::kRefusedRecord, 3},
                      RefusalCase{"kudaku-replay", SecureDomain::kRefusedReplay, 3},
                      RefusalCase{"kudaku-latency", SecureDomain::kRefusedLatency, 2},
                      RefusalCase{"kudaku-bridge", SecureDomain::kRefusedBridge, 3},
                      RefusalCase{"kudaku-snapshot", SecureDomain::kRefusedSnapshot, 2},
                      RefusalCase{"kudaku-driver-template", SecureDomain::kRefusedDriverTemplate, 3}),
    [](const ::testing::TestParamInfo<RefusalCase>& i) {
      // "kudaku-driver-template" -> "DriverTemplate"
      std::string n;
      bool upper = true;
      for (const char* c = i.param.name + 7; *c != '\0'; ++c) {  // after "kudaku-"
        if (*c == '-') {
          upper = true;
          continue;
        }
        n += upper ? static_cast<char>(std::toupper(static_cast<unsigned char>(*c))) : *c;
        upper = false;
      }
      return n;
    });

// Every program the project installs (cmake/KudakuInstall.cmake's kudaku_programs, the .deb's
// bin/) is refused above, or opens no DDS entity at all: its binary does not even import
// Cyclone's dds_create_participant, so no refusal can reach it.
TEST(SecureRefusals, CoverEveryInstalledProgram) {
  const std::string install = slurp(KUDAKU_INSTALL_CMAKE);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(install, m, std::regex(R"(set\(kudaku_programs([^)]*)\))"))) << install;
  std::vector<std::string> installed;
  {
    std::istringstream words(m[1].str());
    for (std::string w; words >> w;) installed.push_back(w);
  }
  ASSERT_GE(installed.size(), 8u) << m[1].str();
  const std::vector<std::string> refused = {"kudaku-server", "kudaku-tool",     "kudaku-view",
                                            "kudaku-record", "kudaku-replay",   "kudaku-latency",
                                            "kudaku-bridge", "kudaku-snapshot", "kudaku-driver-template"};
  const std::map<std::string, std::string> without_dds = {{"kudaku-sim", KUDAKU_SIM_BIN},
                                                          {"kudaku-scene-png", KUDAKU_SCENE_PNG_BIN}};
  for (const std::string& p : installed) {
    if (std::find(refused.begin(), refused.end(), p) != refused.end()) continue;
    const auto it = without_dds.find(p);
    if (it == without_dds.end()) {
      ADD_FAILURE() << p << " is installed but has no refusal case in SecureRefusal";
      continue;
    }
    const std::string binary = slurp(it->second);
    ASSERT_GT(binary.size(), 1000u) << it->second;
    EXPECT_EQ(binary.find("dds_create_participant"), std::string::npos)
        << p << " imports dds_create_participant: it needs a refusal case";
  }
  // The one program of the refusal list that is not in kudaku_programs is installed as source.
  EXPECT_NE(install.find("driver_template"), std::string::npos);
}

}  // namespace
}  // namespace kudaku::test
