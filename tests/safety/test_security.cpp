// DDS Security, working (docs/safety.md, "Locking a deployment down"): identities made by
// scripts/security/make-identities.sh, config/cyclonedds-secure.xml, the real binaries. The
// device's commands are applied; a participant without an identity is never matched; a viewer
// identity cannot write ToolCommand; kudaku-tool, kudaku-record, kudaku-latency and kudaku-view
// work in it.
#include "test_files.hpp"
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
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

}  // namespace
}  // namespace kudaku::test
