// tests/install: `cmake --install` of this build tree into a temporary prefix, and what a user
// does with it (docs/deploy.md): the installed server finds its configuration and scenes there
// and LOAD_SCENE loads from the installed scenes directory; $KUDAKU_CONFIG overrides the default;
// the systemd unit passes systemd-analyze verify; the out-of-tree driver template builds with
// find_package(kudaku) and drives the installed server; a client builds with pkg-config; the LAN
// configuration (alone, with unicast peers, with DDS Security) carries a session.
// Loopback DDS domains 10..19 (one per test).
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "dds/kudaku_dds.hpp"
#include "install_support.hpp"
#include "kudaku_client/control.hpp"
#include "support/child_process.hpp"

namespace fs = std::filesystem;
using kudaku::test::Child;
using kudaku::test::number_after;
using kudaku::test::run;
using kudaku::test::sh_quote;
using kudaku::test::slurp;
using kudaku::test::wait_for_text;

namespace {

enum Domain : int {
  kInstalledServer = 10,
  kDriverTemplate = 11,
  kPkgConfig = 12,
  kLanPeers = 13,
  kLanSecure = 14,
};

const fs::path kWork = KUDAKU_TEST_WORK_DIR;
const fs::path kPrefix = kWork / "prefix";
const std::string kSrc = KUDAKU_SOURCE_DIR;

fs::path in_prefix(const std::string& rel) { return kPrefix / rel; }

// One install for the whole program, as a user would run it.
class Install : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::remove_all(kPrefix);
    install_ = run(std::string(KUDAKU_CMAKE_COMMAND) + " --install " + sh_quote(KUDAKU_BINARY_DIR) +
                   " --prefix " + sh_quote(kPrefix.string()));
  }
  void SetUp() override {
    ASSERT_EQ(install_.rc, 0) << install_.output;
    ::unsetenv("KUDAKU_CONFIG");
  }
  static kudaku::test::RunResult install_;
};
kudaku::test::RunResult Install::install_;

// The installed server, from the working directory / (nothing relative to the source tree),
// with the given extra arguments; its output in `log`.
std::unique_ptr<Child> installed_server(int domain, const fs::path& log,
                                        std::vector<std::string> extra = {},
                                        std::vector<std::string> env = {}) {
  fs::remove(log);  // so that a line of an earlier run is never taken for this one's
  std::vector<std::string> argv{"/usr/bin/env", "-C", "/"};
  argv.insert(argv.end(), env.begin(), env.end());
  argv.push_back(in_prefix("bin/kudaku-server").string());
  argv.insert(argv.end(), {"--domain", std::to_string(domain)});
  argv.insert(argv.end(), extra.begin(), extra.end());
  return std::make_unique<Child>(argv, log.string());
}

bool wait_running(const fs::path& log) { return wait_for_text(log, "running: domain", 60); }

}  // namespace

TEST_F(Install, PutsProgramsConfigurationScenesIdlAndPackageFilesIntoThePrefix) {
  for (const char* rel :
       {"bin/kudaku-server", "bin/kudaku-sim", "bin/kudaku-tool", "bin/kudaku-record",
        "bin/kudaku-replay", "bin/kudaku-latency", "bin/kudaku-snapshot", "bin/kudaku-bridge",
        "etc/kudaku/server.yaml", "etc/kudaku/cyclonedds.xml", "etc/kudaku/cyclonedds-secure.xml",
        "etc/kudaku/cyclonedds-lan.xml", "etc/kudaku/cyclonedds-security.xml",
        "share/kudaku/scenes/poke.yaml", "share/kudaku/scenes/classes/smash.yaml",
        "share/kudaku/idl/kudaku.idl", "share/kudaku/security/make-identities.sh",
        "share/kudaku/examples/driver_template/CMakeLists.txt",
        "lib/systemd/system/kudaku-server.service", "lib/sysusers.d/kudaku.conf",
        "include/kudaku/kudaku.h", "include/kudaku/dds/kudaku_dds.hpp",
        "include/kudaku/kudaku_client/ownership.hpp", "include/kudaku/mcap/reader.hpp"}) {
    EXPECT_TRUE(fs::is_regular_file(in_prefix(rel))) << rel;
  }
  const fs::path libdir = in_prefix(KUDAKU_INSTALL_LIBDIR);
  for (const char* rel : {"libkudaku_idl.a", "libkudaku_dds.a", "libkudaku_client_common.a",
                          "libkudaku_mcap.a", "cmake/kudaku/kudakuConfig.cmake",
                          "cmake/kudaku/kudakuConfigVersion.cmake",
                          "cmake/kudaku/kudakuTargets.cmake", "pkgconfig/kudaku.pc"}) {
    EXPECT_TRUE(fs::is_regular_file(libdir / rel)) << rel;
  }
  // The installed server.yaml points at the installed scenes, in absolute paths.
  const std::string yaml = slurp(in_prefix("etc/kudaku/server.yaml"));
  EXPECT_NE(yaml.find("\nscene: " + in_prefix("share/kudaku/scenes/poke.yaml").string()),
            std::string::npos) << yaml;
  EXPECT_NE(yaml.find("\n  dir: " + in_prefix("share/kudaku/scenes").string()), std::string::npos)
      << yaml;
  const std::string unit = slurp(in_prefix("lib/systemd/system/kudaku-server.service"));
  EXPECT_NE(unit.find("ExecStart=" + in_prefix("bin/kudaku-server").string() + " --config " +
                      in_prefix("etc/kudaku/server.yaml").string()),
            std::string::npos) << unit;
  EXPECT_NE(slurp(libdir / "pkgconfig/kudaku.pc").find("prefix=" + kPrefix.string() + "\n"),
            std::string::npos);
  // The IDL is the repository's, byte for byte.
  EXPECT_EQ(slurp(in_prefix("share/kudaku/idl/kudaku.idl")), slurp(kSrc + "/idl/kudaku.idl"));
}

TEST_F(Install, TheUnitFilePassesSystemdAnalyzeVerify) {
  if (run("command -v systemd-analyze").rc != 0)
    GTEST_SKIP() << "systemd-analyze is not installed: the unit file is not checked";
  // verify exits 0 on unknown keys and values it ignores: its output must be empty too.
  const auto r = run("systemd-analyze verify " +
                     sh_quote(in_prefix("lib/systemd/system/kudaku-server.service").string()));
  EXPECT_EQ(r.rc, 0) << r.output;
  EXPECT_EQ(r.output, "");
}

TEST_F(Install, TheInstalledServerReadsItsInstalledConfigurationAndLoadsOnlyInstalledScenes) {
  // A scene that exists only in the installed scenes directory.
  fs::copy_file(in_prefix("share/kudaku/scenes/drop.yaml"),
                in_prefix("share/kudaku/scenes/only_installed.yaml"),
                fs::copy_options::overwrite_existing);
  const fs::path log = kWork / "installed_server.log";
  auto server = installed_server(kInstalledServer, log);
  ASSERT_TRUE(wait_running(log)) << slurp(log);
  const std::string text = slurp(log);
  EXPECT_NE(text.find(in_prefix("share/kudaku/scenes/poke.yaml").string()), std::string::npos)
      << text;
  EXPECT_NE(text.find("scenes from " + in_prefix("share/kudaku/scenes").string()), std::string::npos)
      << text;

  kudaku::dds::Domain domain(kInstalledServer, kudaku::dds::loopback_config());
  kudaku::dds::Participant participant(domain);
  kudaku::client::ControlClient control(participant, kudaku::client::unique_client_id("install"));
  const auto loaded = control.request(kudaku_CONTROL_LOAD_SCENE, "only_installed", {}, 30.0);
  EXPECT_TRUE(loaded.ok) << loaded.message;
  const auto outside = control.request(kudaku_CONTROL_LOAD_SCENE, "../../etc/kudaku/server", {}, 30.0);
  EXPECT_FALSE(outside.ok) << outside.message;
  server->stop();
  fs::remove(in_prefix("share/kudaku/scenes/only_installed.yaml"));
}

TEST_F(Install, KudakuConfigOverridesTheInstalledDefault) {
  const fs::path log = kWork / "config_override.log";
  auto server = installed_server(kInstalledServer, log, {"--ticks", "1"},
                                 {"KUDAKU_CONFIG=/nonexistent/kudaku/server.yaml"});
  EXPECT_EQ(server->wait(60), 2) << slurp(log);
  EXPECT_NE(slurp(log).find("/nonexistent/kudaku/server.yaml"), std::string::npos) << slurp(log);
}

TEST_F(Install, TheDriverTemplateBuildsWithFindPackageAndDrivesTheInstalledServer) {
  // Built from the installed copy of the template, as a driver's own repository would.
  const fs::path build = kWork / "driver-build";
  fs::remove_all(build);
  const std::string launcher =
      std::string(KUDAKU_CXX_LAUNCHER).empty()
          ? ""
          : " -DCMAKE_CXX_COMPILER_LAUNCHER=" + sh_quote(KUDAKU_CXX_LAUNCHER);
  const auto configure =
      run(std::string(KUDAKU_CMAKE_COMMAND) + " -S " +
          sh_quote(in_prefix("share/kudaku/examples/driver_template").string()) + " -B " +
          sh_quote(build.string()) + " -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo" +
          " -DCMAKE_MAKE_PROGRAM=" + sh_quote(KUDAKU_MAKE_PROGRAM) +
          " -DCMAKE_CXX_COMPILER=" + sh_quote(KUDAKU_CXX_COMPILER) + launcher +
          " -DCMAKE_PREFIX_PATH=" + sh_quote(kPrefix.string()));
  ASSERT_EQ(configure.rc, 0) << configure.output;
  // The package found is the one just installed.
  EXPECT_NE(configure.output.find("kudaku 0.1.0 from " +
                                  (in_prefix(KUDAKU_INSTALL_LIBDIR) / "cmake/kudaku").string()),
            std::string::npos)
      << configure.output;
  const auto compile = run(std::string(KUDAKU_CMAKE_COMMAND) + " --build " + sh_quote(build.string()));
  ASSERT_EQ(compile.rc, 0) << compile.output;

  const fs::path log = kWork / "driver_server.log";
  auto server = installed_server(kDriverTemplate, log);
  ASSERT_TRUE(wait_running(log)) << slurp(log);
  // Ten seconds: three pokes into the block. (Whether the force in contact is already ramped in
  // depends on the load: after a watchdog gap the server re-anchors and ramps in again, so only
  // that a force was rendered and that the tool touched the block are asserted.)
  const auto driver = run((build / "kudaku-driver-template").string() + " --domain " +
                          std::to_string(kDriverTemplate) + " --dds-config " +
                          sh_quote(in_prefix("etc/kudaku/cyclonedds.xml").string()) +
                          " --duration 10 --wait-server 60");
  server->stop();
  const std::string& out = driver.output;
  ASSERT_EQ(driver.rc, 0) << out << slurp(log);
  // It owned the tool, moved it into the block, rendered the force the server sent it; at the
  // end its force is zero.
  EXPECT_GT(number_after(out, "owned "), 100) << out;
  EXPECT_GT(number_after(out, "max contacts "), 0) << out;
  EXPECT_GT(number_after(out, "max force "), 0.05) << out;
  EXPECT_LT(number_after(out, "max force "), 3.3 + 1e-9) << out;  // the touch profile's limit
  EXPECT_NE(out.find("stopped: disengaged command sent, device force 0.0000 N"), std::string::npos)
      << out;
  EXPECT_NE(out.find(", 0 write errors"), std::string::npos) << out;
}

TEST_F(Install, AClientBuildsWithPkgConfig) {
  const std::string pc = "PKG_CONFIG_PATH=" +
                         sh_quote((in_prefix(KUDAKU_INSTALL_LIBDIR) / "pkgconfig").string()) +
                         " pkg-config";
  const auto flags = run(pc + " --cflags --libs kudaku");
  ASSERT_EQ(flags.rc, 0) << flags.output;
  EXPECT_NE(flags.output.find("-I" + in_prefix("include/kudaku").string()), std::string::npos)
      << flags.output;
  const fs::path exe = kWork / "pkgconfig_client";
  const auto compile = run(std::string(KUDAKU_CXX_COMPILER) + " -std=c++20 -O1 -o " +
                           sh_quote(exe.string()) + " " +
                           sh_quote(kSrc + "/tests/install/pkgconfig_client.cpp") + " $(" + pc +
                           " --cflags --libs kudaku)");
  ASSERT_EQ(compile.rc, 0) << compile.output;
  const auto r = run(exe.string() + " " + std::to_string(kPkgConfig));
  EXPECT_EQ(r.rc, 0) << r.output;
  EXPECT_NE(r.output.find("kudaku/ToolCommand on domain 12"), std::string::npos) << r.output;
}

namespace {

// The LAN configuration on the loopback interface (the test cannot use a real network), with
// the unicast peer 127.0.0.1 added by a second configuration, as docs/deploy.md shows for a
// network without multicast; `extra` is appended to the list.
std::string lan_uri(const std::string& extra = "") {
  std::string uri = "file://" + in_prefix("etc/kudaku/cyclonedds-lan.xml").string() +
                    ",<CycloneDDS><Domain id=\"any\"><Discovery><Peers><Peer address=\"127.0.0.1\"/>"
                    "</Peers></Discovery></Domain></CycloneDDS>";
  if (!extra.empty()) uri += "," + extra;
  return uri;
}

// Where Debian's Cyclone keeps its security plugins (as scripts/demo.sh finds them).
std::string security_libs() {
  auto r = run("dirname \"$(dpkg -L libddsc0debian 2>/dev/null | grep '/libdds_security_auth.so$' "
               "| head -n1)\"");
  while (!r.output.empty() && r.output.back() == '\n') r.output.pop_back();
  return r.output;
}

}  // namespace

TEST_F(Install, TheLanConfigurationWithUnicastPeersCarriesASession) {
  const std::string uri = lan_uri();
  const fs::path log = kWork / "lan_server.log";
  auto server = installed_server(kLanPeers, log, {"--set", "dds.config=\"\""},
                                 {"KUDAKU_DDS_INTERFACE=lo", "CYCLONEDDS_URI=" + uri});
  ASSERT_TRUE(wait_running(log)) << slurp(log);
  ::setenv("KUDAKU_DDS_INTERFACE", "lo", 1);
  kudaku::dds::Domain domain(kLanPeers, uri);
  kudaku::dds::Participant participant(domain);
  kudaku::client::ControlClient control(participant, kudaku::client::unique_client_id("lan"));
  const auto reply = control.request(kudaku_CONTROL_LOAD_SCENE, "drop", {}, 30.0);
  EXPECT_TRUE(reply.ok) << reply.message << slurp(log);
  ::unsetenv("KUDAKU_DDS_INTERFACE");
}

TEST_F(Install, TheLanConfigurationCombinesWithDdsSecurity) {
  // Identities made by the installed script, as a lab would.
  const fs::path ids = kWork / "identities";
  fs::remove_all(ids);
  const auto made = run("bash " + sh_quote(in_prefix("share/kudaku/security/make-identities.sh").string()) +
                        " " + sh_quote(ids.string()));
  ASSERT_EQ(made.rc, 0) << made.output;
  const std::string libs = security_libs();
  ASSERT_FALSE(libs.empty() || libs == ".") << "Cyclone's security plugins not found";
  const std::string uri =
      lan_uri("file://" + in_prefix("etc/kudaku/cyclonedds-security.xml").string());
  const fs::path log = kWork / "lan_secure_server.log";
  auto server = installed_server(kLanSecure, log, {"--set", "dds.config=\"\""},
                                 {"KUDAKU_DDS_INTERFACE=lo", "CYCLONEDDS_URI=" + uri,
                                  "KUDAKU_SECURITY_DIR=" + ids.string(), "KUDAKU_IDENTITY=server",
                                  "KUDAKU_DDS_SECURITY_LIBS=" + libs});
  ASSERT_TRUE(wait_running(log)) << slurp(log);
  ::setenv("KUDAKU_DDS_INTERFACE", "lo", 1);
  ::setenv("KUDAKU_SECURITY_DIR", ids.c_str(), 1);
  ::setenv("KUDAKU_DDS_SECURITY_LIBS", libs.c_str(), 1);
  {
    // The operator identity may send control requests: it is answered.
    ::setenv("KUDAKU_IDENTITY", "operator", 1);
    kudaku::dds::Domain domain(kLanSecure, uri);
    kudaku::dds::Participant participant(domain);
    kudaku::client::ControlClient control(participant, kudaku::client::unique_client_id("secure"));
    const auto reply = control.request(kudaku_CONTROL_LOAD_SCENE, "drop", {}, 30.0);
    EXPECT_TRUE(reply.ok) << reply.message << slurp(log);
  }
  for (const char* v : {"KUDAKU_DDS_INTERFACE", "KUDAKU_SECURITY_DIR", "KUDAKU_DDS_SECURITY_LIBS",
                        "KUDAKU_IDENTITY"})
    ::unsetenv(v);
  {
    // Without an identity (the LAN configuration alone) nothing matches: no reply.
    ::setenv("KUDAKU_DDS_INTERFACE", "lo", 1);
    kudaku::dds::Domain domain(kLanSecure, lan_uri());
    kudaku::dds::Participant participant(domain);
    kudaku::client::ControlClient control(participant, kudaku::client::unique_client_id("open"));
    EXPECT_THROW(control.request(kudaku_CONTROL_LOAD_SCENE, "drop", {}, 3.0), std::runtime_error);
    ::unsetenv("KUDAKU_DDS_INTERFACE");
  }
  fs::remove_all(ids);
}
