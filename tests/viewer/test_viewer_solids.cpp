// kudaku-view's solids, looked at as a person would (docs/viewer.md, "Solids"): a box before and
// after a crack, published by this test exactly as the server publishes it (BodyTopology,
// BodyState, BodySurface from the server's own SurfaceFeed over the core's lattice, SimStatus),
// drawn by kudaku-view under Xvfb with software OpenGL, and the pictures' pixels checked: the
// intact box is one solid with no background showing through it (no background pixel enclosed
// by the drawing) and no crack shade; after the
// box is cut in two and its halves pulled apart the crack shade appears, on the faces the cut
// exposed; the wire frame of the same box shows the background through its gaps. Loopback
// domain 57 with a discovery tag of its own. Fails (never skips) when Xvfb is missing.
#include <cairo.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "app/surface_feed.hpp"
#include "child_process.hpp"
#include "cut_box.hpp"
#include "core/world.hpp"
#include "dds/kudaku_dds.hpp"
#include "solid_picture.hpp"
#include "test_files.hpp"
#include "xvfb.hpp"

namespace {

namespace fs = std::filesystem;
namespace kd = kudaku::dds;
using kudaku::test::Child;
using kudaku::test::slurp;
using kudaku::test::Xvfb;
const std::string kSrc = KUDAKU_SOURCE_DIR;
constexpr int kDomain = 57;

// A PNG the viewer wrote, looked at by its pixels (tests/support/solid_picture.hpp); width 0 when
// it cannot be read.
using Picture = kudaku::test::SolidLook;
Picture look(const std::string& png) {
  cairo_surface_t* s = cairo_image_surface_create_from_png(png.c_str());
  if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS) {
    cairo_surface_destroy(s);
    return {};
  }
  const int stride = cairo_image_surface_get_stride(s);
  const unsigned char* d = cairo_image_surface_get_data(s);
  const Picture p = kudaku::test::look_at_solids(
      cairo_image_surface_get_width(s), cairo_image_surface_get_height(s), [&](int x, int y) {
        return *reinterpret_cast<const uint32_t*>(d + y * stride + 4 * x);
      });
  cairo_surface_destroy(s);
  return p;
}

// A box of 7 x 7 x 5 masses, published as kudaku-server publishes a scene's body; cut() breaks
// every spring across its middle height and lifts the upper half by 3 spacings.
class FakeServer {
 public:
  FakeServer(const std::string& config)
      : domain_(kDomain, kd::config_file_uri(config)),
        participant_(domain_),
        topo_topic_(participant_),
        state_topic_(participant_),
        status_topic_(participant_),
        surface_topic_(participant_),
        topo_writer_(topo_topic_),
        state_writer_(state_topic_),
        status_writer_(status_topic_),
        surface_writer_(surface_topic_),
        world_(kudaku::test::free_box(7, 7, 5)),
        feed_(world_.model()) {
    const kudaku::core::Model& m = world_.model();
    kd::Sample<kudaku_BodyTopology> t;
    t->body_id = 0;
    t->generation = 0;
    t->name = dds_string_dup("box");
    t->mass_count = static_cast<uint32_t>(m.mass_count());
    t->spacing = 0.01;
    kd::resize(t->springs, static_cast<uint32_t>(m.spring_count()));
    kd::resize(t->rest_lengths, static_cast<uint32_t>(m.spring_count()));
    for (kudaku::core::Index k = 0; k < m.spring_count(); ++k) {
      t->springs._buffer[k] = {static_cast<uint32_t>(m.spring_a[k]), static_cast<uint32_t>(m.spring_b[k])};
      t->rest_lengths._buffer[k] = 0.01;
    }
    topo_writer_.write(*t);
    positions_ = world_.state().position_m;
    springs_.assign(m.spring_count(), kudaku_SPRING_ELASTIC);
    publish_surface();
    thread_ = std::thread([this] { run(); });
  }
  ~FakeServer() {
    stop_ = true;
    thread_.join();
  }

  void cut() {
    std::lock_guard<std::mutex> lock(mutex_);
    const kudaku::core::Model& m = world_.model();
    const double zc = kudaku::test::middle_height(positions_);
    kudaku::test::springs_across(m, positions_, zc, [&](kudaku::core::Index k) { springs_[k] = kudaku_SPRING_BROKEN; });
    for (auto& p : positions_)
      if (p.z() > zc) p.z() += 0.03;
    ++tick_;
    publish_surface();
  }

  int surface_samples() const { return surface_samples_; }

 private:
  void publish_surface() {
    if (!feed_.update(0, springs_)) return;
    feed_.fill(0, 0, tick_, *surface_);
    surface_writer_.write(*surface_);
    ++surface_samples_;
  }

  void run() {
    kd::Sample<kudaku_BodyState> st;
    kudaku_SimStatus status{};
    while (!stop_) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        st->body_id = 0;
        st->generation = 0;
        st->tick = tick_;
        kd::resize(st->positions, static_cast<uint32_t>(positions_.size()));
        for (std::size_t i = 0; i < positions_.size(); ++i)
          st->positions._buffer[i] = {static_cast<float>(positions_[i].x()),
                                      static_cast<float>(positions_[i].y()),
                                      static_cast<float>(positions_[i].z())};
        kd::resize(st->spring_state, static_cast<uint32_t>(springs_.size()));
        std::copy(springs_.begin(), springs_.end(), st->spring_state._buffer);
        st->fragment_count = 1;
        status.tick = tick_;
        status.generation = 0;
        status.run_state = kudaku_RUN_STATE_RUNNING;
      }
      state_writer_.write(*st);
      status_writer_.write(status);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }

  kd::Domain domain_;
  kd::Participant participant_;
  kd::Topic<kudaku_BodyTopology> topo_topic_;
  kd::Topic<kudaku_BodyState> state_topic_;
  kd::Topic<kudaku_SimStatus> status_topic_;
  kd::Topic<kudaku_BodySurface> surface_topic_;
  kd::Writer<kudaku_BodyTopology> topo_writer_;
  kd::Writer<kudaku_BodyState> state_writer_;
  kd::Writer<kudaku_SimStatus> status_writer_;
  kd::Writer<kudaku_BodySurface> surface_writer_;
  kudaku::core::World world_;
  kudaku::server::SurfaceFeed feed_;
  kd::Sample<kudaku_BodySurface> surface_;
  std::mutex mutex_;
  std::vector<kudaku::core::Vec3> positions_;
  std::vector<uint8_t> springs_;
  uint64_t tick_ = 1;
  int surface_samples_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

class ViewerSolids : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_STRNE(KUDAKU_XVFB, "")
        << "Xvfb not found: install xvfb and xauth (scripts/packages.txt) and re-run cmake";
    dir_ = (fs::temp_directory_path() / ("kudaku_viewer_solids_" + std::to_string(::getpid()))).string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    std::string c = slurp(kSrc + "/config/cyclonedds.xml");
    const auto at = c.find("<Discovery>");
    ASSERT_NE(at, std::string::npos);
    c.replace(at, 11, "<Discovery><Tag>kudaku-viewer-solids-" + std::to_string(::getpid()) + "</Tag>");
    dds_config_ = dir_ + "/cyclonedds.xml";
    std::ofstream(dds_config_) << c;
  }
  // KUDAKU_KEEP_PICTURES=1 keeps the pictures of a passing run too.
  void TearDown() override {
    if (!HasFailure() && std::getenv("KUDAKU_KEEP_PICTURES") == nullptr) fs::remove_all(dir_);
    else std::cerr << "logs and pictures kept in " << dir_ << "\n";
  }

  Picture shot(const std::string& display, const std::string& name, const std::string& mode) {
    const std::string png = dir_ + "/" + name + ".png";
    Child view({KUDAKU_VIEW_BIN, "--domain", std::to_string(kDomain), "--dds-config", dds_config_,
                "--screenshot", png, "--after", "1.5", "--draw", mode, "--no-overlay",
                "--no-floor", "--width", "480", "--height", "360"},
               dir_ + "/" + name + ".log", "", display);
    EXPECT_EQ(view.wait(60), 0) << slurp(dir_ + "/" + name + ".log");
    log_ = slurp(dir_ + "/" + name + ".log");
    std::cerr << log_;
    return look(png);
  }

  std::string dir_, dds_config_, log_;
};

TEST_F(ViewerSolids, ABoxIsClosedBeforeACrackAndShowsItsFacesAfter) {
  Xvfb x(KUDAKU_XVFB, 180, dir_);
  ASSERT_FALSE(x.display.empty()) << "Xvfb did not start: " << slurp(dir_ + "/xvfb.log");
  FakeServer server(dds_config_);

  const Picture intact = shot(x.display, "intact", "solid");
  ASSERT_EQ(intact.width, 480);
  EXPECT_NE(log_.find("server live, 1 bodies"), std::string::npos);
  EXPECT_EQ(log_.find(" 0 triangles drawn"), std::string::npos) << "no surface drawn";
  EXPECT_GT(intact.body, 480 * 360 / 10) << "the box covers little of the picture";
  EXPECT_GT(intact.surface, intact.body * 9 / 10) << "not the lit surface colour";
  EXPECT_EQ(intact.crack, 0) << "crack shade on an intact box";
  EXPECT_EQ(intact.holes, 0) << "background shows through the closed box";

  // The same box as a wire frame: the background shows between its springs (so the check of
  // holes above can fail).
  const Picture wire = shot(x.display, "wire", "wire");
  EXPECT_GT(wire.holes, wire.body / 5);

  server.cut();
  EXPECT_EQ(server.surface_samples(), 2);
  const Picture cracked = shot(x.display, "cracked", "solid");
  EXPECT_GT(cracked.crack, cracked.body / 20) << "no crack faces seen in the gap";
  EXPECT_GT(cracked.surface, cracked.body / 2);

  // Both: the solid with its wire frame over it.
  const Picture both = shot(x.display, "both", "both");
  EXPECT_GT(both.crack, 0);
  EXPECT_NE(log_.find("(both)"), std::string::npos);
}

}  // namespace
