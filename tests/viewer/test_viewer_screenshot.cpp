// kudaku-view --screenshot under Xvfb (software OpenGL) against a real kudaku-server: the PNG is
// not blank and shows elastic (cyan) springs for the poke scene and yielded (red) springs for the
// crush drop; without a server it shows the waiting state and no springs. Fails (never skips)
// when Xvfb is missing.
#include "test_files.hpp"
#include <cairo.h>
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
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
#include "xvfb.hpp"

namespace {

using kudaku::test::slurp;

namespace fs = std::filesystem;
const std::string kSrc = KUDAKU_SOURCE_DIR;

// Loopback domain ids of tests/viewer: config/cyclonedds.xml has ports up to 231 and 200-229 are
// taken, so 230 and 231 are shared with tests/replay; a discovery tag per test (tagged_config())
// keeps the processes of different tests from seeing each other.
constexpr int kDomainPoke = 230, kDomainCrush = 231;

using kudaku::test::Child;
using kudaku::test::Xvfb;

struct Counts {
  int width = 0, height = 0;
  long non_background = 0, cyan = 0, red = 0, yellow = 0;
};

bool near(uint32_t px, int r, int g, int b, int tol) {
  const int pr = (px >> 16) & 255, pg = (px >> 8) & 255, pb = px & 255;
  return std::abs(pr - r) <= tol && std::abs(pg - g) <= tol && std::abs(pb - b) <= tol;
}

// Pixel counts of the PNG above its bottom 40 rows (where the legend's colour swatches are).
Counts count_colours(const std::string& png) {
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
      // The colours of server/render/render.hpp, as kudaku-view draws them.
      if (!near(px, 20, 23, 28, 6)) ++c.non_background;
      if (near(px, 0, 199, 209, 30)) ++c.cyan;     // kElasticColour (0, .78, .82)
      if (near(px, 235, 31, 26, 30)) ++c.red;      // kYieldedColour (.92, .12, .10)
      if (near(px, 255, 204, 51, 30)) ++c.yellow;  // the "waiting for server" title
    }
  cairo_surface_destroy(s);
  return c;
}

class ViewerScreenshot : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_STRNE(KUDAKU_XVFB, "")
        << "Xvfb not found: install xvfb and xauth (scripts/packages.txt) and re-run cmake";
    dir_ = (fs::temp_directory_path() /
            ("kudaku_viewer_" + std::string(::testing::UnitTest::GetInstance()
                                                ->current_test_info()
                                                ->name()) +
             "_" + std::to_string(::getpid())))
               .string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // config/cyclonedds.xml with a discovery tag of this test: only participants with the same
    // tag discover each other.
    std::string c = slurp(kSrc + "/config/cyclonedds.xml");
    const auto at = c.find("<Discovery>");
    ASSERT_NE(at, std::string::npos);
    c.replace(at, 11, "<Discovery><Tag>kudaku-viewer-test-" + std::to_string(::getpid()) +
                          "-" + std::to_string(reinterpret_cast<std::uintptr_t>(this)) + "</Tag>");
    dds_config_ = dir_ + "/cyclonedds.xml";
    std::ofstream(dds_config_) << c;
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
    else std::cerr << "logs and screenshot kept in " << dir_ << "\n";
  }

  // Runs kudaku-view --screenshot on `display`; returns its exit code.
  // The wire frame (springs and masses): what these tests look at; the solids are
  // test_viewer_solids.cpp's.
  int screenshot(const std::string& display, int domain, double after_s, const std::string& png) {
    Child view({KUDAKU_VIEW_BIN, "--domain", std::to_string(domain), "--dds-config", dds_config_,
                "--screenshot", png, "--after", std::to_string(after_s), "--draw", "wire"},
               dir_ + "/view.log", "", display);
    const int rc = view.wait(after_s + 60);
    view_log_ = slurp(dir_ + "/view.log");
    std::cerr << view_log_;
    return rc;
  }

  std::unique_ptr<Child> server(int domain, const std::string& scene) {
    std::vector<std::string> a{KUDAKU_SERVER_BIN, "--config", kSrc + "/config/server.yaml",
                               "--domain", std::to_string(domain), "--dds-config", dds_config_};
    if (!scene.empty()) a.insert(a.end(), {"--scene", kSrc + "/config/scenes/" + scene});
    auto c = std::make_unique<Child>(a, dir_ + "/server.log");
    // Ready when it logs "running:" (its tick loop has started).
    for (int i = 0; i < 1500 && c->running(); ++i) {
      if (slurp(dir_ + "/server.log").find("] running:") != std::string::npos) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_TRUE(c->running()) << slurp(dir_ + "/server.log");
    return c;
  }

  std::string dir_, dds_config_, view_log_;
};

TEST_F(ViewerScreenshot, WaitingForServerThenElasticSprings) {
  Xvfb x(KUDAKU_XVFB, 99, dir_);
  ASSERT_FALSE(x.display.empty()) << "Xvfb did not start: " << slurp(dir_ + "/xvfb.log");

  const std::string waiting = dir_ + "/waiting.png";
  ASSERT_EQ(screenshot(x.display, kDomainPoke, 1.0, waiting), 0);
  const Counts w = count_colours(waiting);
  ASSERT_EQ(w.width, 1024);
  EXPECT_GT(w.non_background, 10000) << "blank";
  EXPECT_GT(w.yellow, 200) << "no 'waiting for server' title";
  EXPECT_EQ(w.cyan, 0);
  EXPECT_NE(view_log_.find("waiting for server, 0 bodies"), std::string::npos);

  auto srv = server(kDomainPoke, "");  // server.yaml's scene: poke
  const std::string live = dir_ + "/poke.png";
  ASSERT_EQ(screenshot(x.display, kDomainPoke, 2.0, live), 0);
  const Counts c = count_colours(live);
  EXPECT_GT(c.non_background, 10000) << "blank";
  EXPECT_GT(c.cyan, 1000) << "no elastic (cyan) springs";
  EXPECT_NE(view_log_.find("server live, 2 bodies"), std::string::npos) << "not live";
}

// A display that answers only after kudaku-view started (an Xvfb started in the background just
// before it, as docs/viewer.md's block does, and slow to come up on a loaded machine): the viewer
// says it waits, then opens it and takes its screenshot.
TEST_F(ViewerScreenshot, WaitsForADisplayThatIsStillStarting) {
  int n = 240;  // apart from the other tests' displays (from :99 and :140)
  while (n < 280 && (fs::exists("/tmp/.X" + std::to_string(n) + "-lock") ||
                     fs::exists("/tmp/.X11-unix/X" + std::to_string(n))))
    ++n;
  ASSERT_LT(n, 280) << "no free display number in :240..:279";
  const std::string display = ":" + std::to_string(n), png = dir_ + "/late.png";
  Child view({KUDAKU_VIEW_BIN, "--domain", std::to_string(kDomainPoke), "--dds-config", dds_config_,
              "--screenshot", png, "--after", "1"},
             dir_ + "/view.log", "", display);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  ASSERT_TRUE(view.running()) << "gave up before the display came: " << slurp(dir_ + "/view.log");
  Child xvfb({KUDAKU_XVFB, display, "-screen", "0", "1280x1024x24", "-nolisten", "tcp", "-noreset"},
             dir_ + "/xvfb.log");
  const int rc = view.wait(60);
  const std::string log = slurp(dir_ + "/view.log");
  EXPECT_EQ(rc, 0) << log;
  EXPECT_NE(log.find("display " + display + " does not answer yet; waiting up to 5 s"), std::string::npos) << log;
  const Counts c = count_colours(png);
  EXPECT_EQ(c.width, 1024) << log;
  EXPECT_GT(c.non_background, 10000) << "blank";
}

TEST_F(ViewerScreenshot, CrushDropShowsYieldedSprings) {
  Xvfb x(KUDAKU_XVFB, 140, dir_);
  ASSERT_FALSE(x.display.empty()) << "Xvfb did not start: " << slurp(dir_ + "/xvfb.log");
  auto srv = server(kDomainCrush, "classes/crush.yaml");
  const std::string png = dir_ + "/crush.png";
  ASSERT_EQ(screenshot(x.display, kDomainCrush, 2.0, png), 0);
  const Counts c = count_colours(png);
  EXPECT_GT(c.non_background, 10000) << "blank";
  EXPECT_GT(c.red, 1000) << "no yielded (red) springs";
  EXPECT_GT(c.cyan, 100) << "no elastic (cyan) springs";
  EXPECT_NE(view_log_.find("server live, 1 bodies"), std::string::npos) << "not live";
}

}  // namespace
