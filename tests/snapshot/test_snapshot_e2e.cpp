// kudaku-snapshot end to end against a real kudaku-server (domain 231, a discovery tag of this
// test in a copy of config/cyclonedds.xml): two PNGs of the size asked with elastic (cyan)
// springs, one with --draw solid showing the lit surfaces and no spring; a clear error and exit code 3 without a server and for a tick already past.
#include "test_files.hpp"
#include <cairo.h>
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"

namespace {

using kudaku::test::slurp;

namespace fs = std::filesystem;
const std::string kSrc = KUDAKU_SOURCE_DIR;
// The last id config/cyclonedds.xml has ports for; shared with tests/viewer and tests/replay,
// kept apart by the discovery tag.
constexpr int kDomain = 231;

using kudaku::test::Child;


std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);)
    if (!l.empty()) out.push_back(l);
  return out;
}

struct Counts {
  int width = 0, height = 0;
  long cyan = 0;
  long surface = 0;  // the solids' lit steel blue (kSurfaceColour .62 .70 .78, or a tool's grey)
};

// Cyan (kElasticColour, 0 .78 .82) pixels above the bottom 40 rows (the legend's swatches).
Counts count_cyan(const std::string& png) {
  Counts c;
  cairo_surface_t* s = cairo_image_surface_create_from_png(png.c_str());
  if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS) {
    cairo_surface_destroy(s);
    return c;
  }
  c.width = cairo_image_surface_get_width(s);
  c.height = cairo_image_surface_get_height(s);
  const int stride = cairo_image_surface_get_stride(s);
  const unsigned char* d = cairo_image_surface_get_data(s);
  for (int y = 0; y < c.height - 40; ++y)
    for (int x = 0; x < c.width; ++x) {
      const uint32_t px = *reinterpret_cast<const uint32_t*>(d + y * stride + 4 * x) & 0xffffff;
      const int r = (px >> 16) & 255, g = (px >> 8) & 255, b = px & 255;
      if (std::abs(r - 0) <= 30 && std::abs(g - 199) <= 30 && std::abs(b - 209) <= 30) ++c.cyan;
      if (b > 60 && b >= r && 2 * r > b && r <= g + 8 && g <= b + 8) ++c.surface;
    }
  cairo_surface_destroy(s);
  return c;
}

class SnapshotE2E : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() /
            ("kudaku_snapshot_" +
             std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
             std::to_string(::getpid())))
               .string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // config/cyclonedds.xml with a discovery tag of this test: only participants with the same
    // tag discover each other (as tests/viewer and tests/replay do).
    std::string c = slurp(kSrc + "/config/cyclonedds.xml");
    const auto at = c.find("<Discovery>");
    ASSERT_NE(at, std::string::npos);
    c.replace(at, 11, "<Discovery><Tag>kudaku-snapshot-test-" + std::to_string(::getpid()) +
                          "-" + std::to_string(reinterpret_cast<std::uintptr_t>(this)) + "</Tag>");
    dds_config_ = dir_ + "/cyclonedds.xml";
    std::ofstream(dds_config_) << c;
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
    else std::cerr << "logs and PNGs kept in " << dir_ << "\n";
  }

  std::unique_ptr<Child> server(int ticks) {
    auto c = std::make_unique<Child>(
        std::vector<std::string>{KUDAKU_SERVER_BIN, "--config", kSrc + "/config/server.yaml",
                                 "--domain", std::to_string(kDomain), "--dds-config", dds_config_,
                                 "--state-every", "10", "--ticks", std::to_string(ticks)},
        dir_ + "/server.out", dir_ + "/server.log");
    // Ready when it logs "running:" (its tick loop has started).
    for (int i = 0; i < 1500 && c->running(); ++i) {
      if (slurp(dir_ + "/server.log").find("] running:") != std::string::npos ||
          slurp(dir_ + "/server.out").find("] running:") != std::string::npos)
        break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_TRUE(c->running()) << slurp(dir_ + "/server.log");
    return c;
  }

  // Runs kudaku-snapshot with `args`; returns its exit code (stdout in out_, stderr in err_).
  int snapshot(std::vector<std::string> args, double wait_s) {
    std::vector<std::string> a{KUDAKU_SNAPSHOT_BIN, "--out", dir_ + "/png", "--domain",
                               std::to_string(kDomain), "--dds-config", dds_config_};
    a.insert(a.end(), args.begin(), args.end());
    Child c(a, dir_ + "/snap.out", dir_ + "/snap.log");
    const int rc = c.wait(wait_s);
    out_ = slurp(dir_ + "/snap.out");
    err_ = slurp(dir_ + "/snap.log");
    std::cerr << err_;
    return rc;
  }

  std::string dir_, dds_config_, out_, err_;
};

TEST_F(SnapshotE2E, TwoSnapshotsWithElasticSprings) {
  auto srv = server(3000);
  ASSERT_EQ(snapshot({"--every-ticks", "500", "--count", "2", "--size", "400x300", "--timeout",
                      "20"},
                     60),
            0);
  const auto files = lines(out_);
  ASSERT_EQ(files.size(), 2u) << out_;
  uint64_t previous = 0;
  for (const auto& f : files) {
    ASSERT_TRUE(fs::exists(f)) << f;
    const std::string name = fs::path(f).filename().string();
    ASSERT_EQ(name.rfind("snapshot_tick", 0), 0u) << name;
    const uint64_t tick = std::stoull(name.substr(13));
    EXPECT_EQ(tick % 500, 0u) << name;
    EXPECT_GT(tick, previous);
    previous = tick;
    const Counts c = count_cyan(f);
    EXPECT_EQ(c.width, 400) << f;
    EXPECT_EQ(c.height, 300) << f;
    EXPECT_GT(c.cyan, 100) << "no elastic (cyan) springs in " << f;
  }
}

// --draw solid: the bodies' surfaces (kudaku/BodySurface) lit, no spring drawn.
TEST_F(SnapshotE2E, SolidsShowTheSurfacesAndNoSpring) {
  auto srv = server(3000);
  ASSERT_EQ(snapshot({"--every-ticks", "500", "--count", "1", "--size", "400x300", "--timeout",
                      "20", "--draw", "solid"},
                     60),
            0);
  const auto files = lines(out_);
  ASSERT_EQ(files.size(), 1u) << out_;
  const Counts c = count_cyan(files[0]);
  EXPECT_EQ(c.width, 400);
  EXPECT_GT(c.surface, 1000) << "no lit surface in " << files[0];
  EXPECT_EQ(c.cyan, 0) << "springs drawn over the solids in " << files[0];
}

TEST_F(SnapshotE2E, TickAlreadyPast) {
  auto srv = server(20000);
  ASSERT_EQ(snapshot({"--at-ticks", "1", "--timeout", "20"}, 60), 3);
  EXPECT_NE(err_.find("tick 1 already past"), std::string::npos);
  EXPECT_EQ(out_, "");
}

TEST_F(SnapshotE2E, NoServerTimesOut) {
  ASSERT_EQ(snapshot({"--at-ticks", "100", "--timeout", "1"}, 30), 3);
  EXPECT_NE(err_.find("no server on domain 231 within 1 s"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir_ + "/png/snapshot_tick100.png"));
}

}  // namespace
