// server/common/install_dirs: where an installed or a build-tree program finds its files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "common/install_dirs.hpp"

namespace fs = std::filesystem;
using kudaku::common::default_server_config;
using kudaku::common::install_dirs_of;
using kudaku::common::sysconf_dir_of;

namespace {

// A fake prefix: <tmp>/<name>/{bin/kudaku-server, share/kudaku/}.
fs::path make_prefix(const std::string& name, bool with_data) {
  const fs::path p = fs::path(testing::TempDir()) / ("kudaku_dirs_" + std::to_string(getpid())) / name;
  fs::create_directories(p / "bin");
  std::ofstream(p / "bin" / "kudaku-server") << "";
  if (with_data) fs::create_directories(p / "share" / "kudaku");
  return p;
}

}  // namespace

TEST(InstallDirs, SysconfdirFollowsGnuInstallDirs) {
  EXPECT_EQ(sysconf_dir_of("/usr"), "/etc");
  EXPECT_EQ(sysconf_dir_of("/usr/"), "/etc");
  EXPECT_EQ(sysconf_dir_of("/usr/local"), "/usr/local/etc");
  EXPECT_EQ(sysconf_dir_of("/opt/kudaku"), "/etc/opt/kudaku");
  EXPECT_EQ(sysconf_dir_of("/opt"), "/opt/etc");
  EXPECT_EQ(sysconf_dir_of("/home/lab/kudaku"), "/home/lab/kudaku/etc");
}

TEST(InstallDirs, AProgramInPrefixBinNextToShareKudakuIsInstalled) {
  const fs::path p = make_prefix("installed", true);
  const auto d = install_dirs_of(p / "bin" / "kudaku-server");
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->prefix, p);
  EXPECT_EQ(d->data, p / "share" / "kudaku");
  EXPECT_EQ(d->sysconf, p / "etc" / "kudaku");
  EXPECT_EQ(default_server_config(nullptr, p / "bin" / "kudaku-server"),
            (p / "etc" / "kudaku" / "server.yaml").string());
}

TEST(InstallDirs, WithoutShareKudakuOrOutsideBinItIsNot) {
  const fs::path p = make_prefix("bare", false);
  EXPECT_FALSE(install_dirs_of(p / "bin" / "kudaku-server").has_value());
  const fs::path q = make_prefix("notbin", true);
  EXPECT_FALSE(install_dirs_of(q / "share" / "kudaku-server").has_value());
  // The build tree's program reads the source tree's configuration.
  EXPECT_EQ(default_server_config(nullptr, p / "bin" / "kudaku-server"),
            std::string(KUDAKU_SOURCE_DIR) + "/config/server.yaml");
  EXPECT_EQ(default_server_config(nullptr, ""), std::string(KUDAKU_SOURCE_DIR) + "/config/server.yaml");
}

TEST(InstallDirs, KudakuConfigOverridesBothUnlessEmpty) {
  const fs::path p = make_prefix("override", true);
  EXPECT_EQ(default_server_config("/srv/lab.yaml", p / "bin" / "kudaku-server"), "/srv/lab.yaml");
  EXPECT_EQ(default_server_config("", p / "bin" / "kudaku-server"),
            (p / "etc" / "kudaku" / "server.yaml").string());
}

TEST(InstallDirs, TheBuildTreesServerIsNotInstalled) {
  EXPECT_FALSE(install_dirs_of(KUDAKU_SERVER_BIN).has_value());
  EXPECT_FALSE(kudaku::common::installed_dirs().has_value());  // this test program
}
