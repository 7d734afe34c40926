// tests/install/test_package: the Debian packages (docs/deploy.md, "The Debian packages"), built
// by CPack from this build tree, installed on this machine, run and purged again:
// /usr/bin/kudaku-server with its default configuration (/etc/kudaku/server.yaml) drives a live
// session with /usr/bin/kudaku-tool; the server started as the systemd unit starts it (the
// kudaku user, the unit's ExecStart and limits) gets SCHED_FIFO and locked memory without any
// capability; the installed unit passes systemd-analyze verify. Root only (it installs
// packages): skipped otherwise, and skipped when kudaku is installed already (it is left alone).
// Whatever happens, both packages are purged at the end (and the kudaku user removed when this
// test made it). Loopback DDS domains 15-17.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <regex>
#include <string>
#include <thread>

#include "install_support.hpp"
#include "support/child_process.hpp"

namespace fs = std::filesystem;
using kudaku::test::Child;
using kudaku::test::number_after;
using kudaku::test::run;
using kudaku::test::RunResult;
using kudaku::test::sh_quote;
using kudaku::test::slurp;
using kudaku::test::wait_for_text;

namespace {

enum Domain : int { kDebServer = 15, kDebUnit = 16, kDebDriver = 17 };

const fs::path kWork = KUDAKU_TEST_WORK_DIR;

bool installed(const std::string& package) {
  return run("dpkg-query -W -f='${Status}' " + package + " | grep -q 'install ok installed'").rc == 0;
}

// dpkg, waiting (up to 2 min) while another dpkg or apt holds its lock.
RunResult dpkg(const std::string& args) {
  RunResult r;
  for (int i = 0; i < 60; ++i) {
    r = run("dpkg " + args);
    if (r.rc == 0 || r.output.find("lock") == std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::seconds(2));
  }
  return r;
}

// Purges both packages on every way out of the test, and the user it made.
struct PurgeGuard {
  bool user_existed = true;
  ~PurgeGuard() {
    dpkg("--purge kudaku-dev kudaku");
    if (!user_existed) run("userdel kudaku");
  }
};

// The unit's ExecStart with its Environment= values substituted, as systemd runs it.
std::string unit_command(const std::string& unit) {
  std::smatch m;
  std::string exec;
  if (std::regex_search(unit, m, std::regex("\nExecStart=([^\n]+)"))) exec = m[1];
  for (const char* var : {"KUDAKU_PRIORITY", "KUDAKU_CPU", "KUDAKU_OPTIONS"}) {
    std::string value;
    if (std::regex_search(unit, m, std::regex(std::string("\nEnvironment=") + var + "=([^\n]*)")))
      value = m[1];
    exec = std::regex_replace(exec, std::regex("\\$\\{" + std::string(var) + "\\}|\\$" + var), value);
  }
  return exec;
}

}  // namespace

TEST(Package, TheDebsInstallAWorkingServerAndToolAndPurgeCleanly) {
  if (::geteuid() != 0)
    GTEST_SKIP() << "installs the .deb packages on this machine: runs as root only (ctest as root, "
                    "as bash scripts/test.sh runs in CI)";
  if (run("command -v dpkg && command -v dpkg-deb").rc != 0)
    GTEST_SKIP() << "dpkg is not available: not a Debian system";
  if (installed("kudaku") || installed("kudaku-dev"))
    GTEST_SKIP() << "kudaku is installed on this machine already (dpkg -l 'kudaku*'): left alone";

  // The one documented command (docs/deploy.md), into a directory of the test's own.
  const fs::path out = kWork / "packages";
  fs::remove_all(out);
  const auto pack = run(std::string(KUDAKU_CPACK_COMMAND) + " --config " +
                        sh_quote(std::string(KUDAKU_BINARY_DIR) + "/CPackConfig.cmake") + " -B " +
                        sh_quote(out.string()));
  ASSERT_EQ(pack.rc, 0) << pack.output;
  fs::path deb, dev;
  for (const auto& e : fs::directory_iterator(out)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("kudaku_", 0) == 0 && e.path().extension() == ".deb") deb = e.path();
    if (name.rfind("kudaku-dev_", 0) == 0 && e.path().extension() == ".deb") dev = e.path();
  }
  ASSERT_FALSE(deb.empty()) << pack.output;
  ASSERT_FALSE(dev.empty()) << pack.output;
  const auto info = run("dpkg-deb -I " + sh_quote(deb.string()));
  EXPECT_NE(info.output.find("libddsc0debian"), std::string::npos) << info.output;  // shlibdeps
  const auto conffiles = run("dpkg-deb --ctrl-tarfile " + sh_quote(deb.string()) +
                             " | tar -xO ./conffiles");
  EXPECT_NE(conffiles.output.find("/etc/kudaku/server.yaml"), std::string::npos) << conffiles.output;

  PurgeGuard guard;
  guard.user_existed = run("getent passwd kudaku").rc == 0;
  const auto inst = dpkg("-i " + sh_quote(deb.string()) + " " + sh_quote(dev.string()));
  ASSERT_EQ(inst.rc, 0) << inst.output;
  ASSERT_TRUE(fs::is_regular_file("/usr/bin/kudaku-server"));
  ASSERT_TRUE(fs::is_regular_file("/etc/kudaku/server.yaml"));
  EXPECT_EQ(run("getent passwd kudaku").rc, 0) << "postinst made no kudaku user";
  const std::string yaml = slurp("/etc/kudaku/server.yaml");
  EXPECT_NE(yaml.find("\nscene: /usr/share/kudaku/scenes/poke.yaml"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("\n  dir: /usr/share/kudaku/scenes"), std::string::npos) << yaml;

  const std::string unit_path = "/usr/lib/systemd/system/kudaku-server.service";
  const std::string unit = slurp(unit_path);
  ASSERT_FALSE(unit.empty());
  if (run("command -v systemd-analyze").rc == 0) {
    const auto verify = run("systemd-analyze verify " + unit_path);
    EXPECT_EQ(verify.rc, 0) << verify.output;
    EXPECT_EQ(verify.output, "");
  }

  {
    // The installed server with its default configuration, from /, and the installed tool.
    const fs::path log = kWork / "deb_server.log";
    fs::remove(log);  // so that a line of an earlier run is never taken for this one's
    Child server({"/usr/bin/env", "-C", "/", "/usr/bin/kudaku-server", "--domain",
                  std::to_string(kDebServer)}, log.string());
    ASSERT_TRUE(wait_for_text(log, "running: domain", 60)) << slurp(log);
    EXPECT_NE(slurp(log).find("/usr/share/kudaku/scenes/poke.yaml"), std::string::npos) << slurp(log);
    const auto tool = run("/usr/bin/kudaku-tool --domain " + std::to_string(kDebServer) +
                          " --dds-config /etc/kudaku/cyclonedds.xml --tool-id 1 --wait-server 30 "
                          "press --start 0.0021 -0.0013 0.07 --target 0.0021 -0.0013 0.049 "
                          "--depth 0.005 --speed 0.02 --hold 4");
    server.stop();
    EXPECT_EQ(tool.rc, 0) << tool.output << slurp(log);
    const auto at = tool.output.rfind("kudaku-tool: tool");
    ASSERT_NE(at, std::string::npos) << tool.output;
    const std::string summary = tool.output.substr(at);
    EXPECT_GT(number_after(summary, "feedback: "), 500) << summary;
    const auto force = summary.find("|force|:");
    ASSERT_NE(force, std::string::npos) << summary;
    EXPECT_GT(number_after(summary.substr(force), ", max "), 0.05) << summary;  // pressed, felt
  }
  {
    // kudaku-dev: the driver template builds with find_package(kudaku) from /usr, no prefix
    // given, and drives the installed server.
    const fs::path build = kWork / "deb-driver-build";
    fs::remove_all(build);
    const std::string launcher =
        std::string(KUDAKU_CXX_LAUNCHER).empty()
            ? ""
            : " -DCMAKE_CXX_COMPILER_LAUNCHER=" + sh_quote(KUDAKU_CXX_LAUNCHER);
    const auto configure = run(std::string(KUDAKU_CMAKE_COMMAND) +
                               " -S /usr/share/kudaku/examples/driver_template -B " +
                               sh_quote(build.string()) + " -G Ninja -DCMAKE_MAKE_PROGRAM=" +
                               sh_quote(KUDAKU_MAKE_PROGRAM) + launcher);
    ASSERT_EQ(configure.rc, 0) << configure.output;
    EXPECT_NE(configure.output.find("kudaku 0.1.0 from /usr/lib"), std::string::npos)
        << configure.output;
    const auto compile = run(std::string(KUDAKU_CMAKE_COMMAND) + " --build " + sh_quote(build.string()));
    ASSERT_EQ(compile.rc, 0) << compile.output;
    const fs::path log = kWork / "deb_driver_server.log";
    fs::remove(log);
    Child server({"/usr/bin/kudaku-server", "--domain", std::to_string(kDebDriver)}, log.string());
    ASSERT_TRUE(wait_for_text(log, "running: domain", 60)) << slurp(log);
    const auto driver = run((build / "kudaku-driver-template").string() + " --domain " +
                            std::to_string(kDebDriver) + " --duration 2 --wait-server 30");
    server.stop();
    EXPECT_EQ(driver.rc, 0) << driver.output;
    EXPECT_GT(number_after(driver.output, "owned "), 0) << driver.output;
    fs::remove_all(build);
  }
  {
    // As systemd starts it: the kudaku user, no capabilities, the unit's ExecStart and its
    // LimitRTPRIO / LimitMEMLOCK (set with prlimit, which needs CAP_SYS_RESOURCE, as systemd
    // has; a container's root may lack it).
    const std::string exec = unit_command(unit);
    ASSERT_NE(exec.find("--priority 80"), std::string::npos) << exec;
    const bool limits = run("prlimit --rtprio=99 --memlock=unlimited true").rc == 0;
    const int cpus = static_cast<int>(std::thread::hardware_concurrency());
    const std::string cmd =
        std::string(limits ? "prlimit --rtprio=99 --memlock=unlimited -- " : "") +
        "setpriv --reuid=kudaku --regid=kudaku --init-groups --inh-caps=-all --bounding-set=-all "
        "env -C / " +
        std::regex_replace(exec, std::regex("--cpu [0-9]+"), "--cpu " + std::to_string(cpus - 1)) +
        " --domain " + std::to_string(kDebUnit) + " --ticks 1000";
    const auto r = run(cmd);
    EXPECT_EQ(r.rc, 0) << cmd << "\n" << r.output;
    if (limits) {
      EXPECT_NE(r.output.find("tick thread at SCHED_FIFO priority 80"), std::string::npos)
          << cmd << "\n" << r.output;
      EXPECT_NE(r.output.find("memory locked (mlockall)"), std::string::npos) << r.output;
      EXPECT_EQ(r.output.find("[warning]"), std::string::npos) << r.output;
    } else {
      // Without the limits the user may not: the server says so and runs on.
      EXPECT_NE(r.output.find("[warning]"), std::string::npos) << r.output;
      std::printf("[   NOTE   ] root here cannot raise RLIMIT_RTPRIO/RLIMIT_MEMLOCK (no "
                  "CAP_SYS_RESOURCE): the unit's limits were not applied; the server ran as kudaku "
                  "without SCHED_FIFO and mlock\n");
    }
  }

  const auto purge = dpkg("--purge kudaku-dev kudaku");
  EXPECT_EQ(purge.rc, 0) << purge.output;
  EXPECT_FALSE(installed("kudaku"));
  EXPECT_FALSE(fs::exists("/usr/bin/kudaku-server"));
  EXPECT_FALSE(fs::exists("/etc/kudaku/server.yaml"));
  EXPECT_FALSE(fs::exists(unit_path));
}
