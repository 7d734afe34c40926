// The hand model and its trace: exact work, tracking, bad parameters, the trace's figures.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "hand/hand_model.hpp"
#include "hand/trace.hpp"

namespace kudaku::hand {
namespace {

HandParams params(const char* grip = "stiff") {
  HandParams p;
  p.device_mass_kg = *device_mass_kg("touch");
  p.grip = *builtin_grip(grip);
  return p;
}

TEST(HandModel, PresetsAndDeviceMasses) {
  for (const std::string& g : builtin_grip_names()) {
    const auto grip = builtin_grip(g);
    ASSERT_TRUE(grip) << g;
    EXPECT_GT(grip->stiffness_n_per_m, 0);
    EXPECT_GT(grip->damping_ns_per_m, 0);
  }
  EXPECT_LT(builtin_grip("relaxed")->stiffness_n_per_m, builtin_grip("stiff")->stiffness_n_per_m);
  EXPECT_FALSE(builtin_grip("limp"));
  EXPECT_LT(*device_mass_kg("touch"), *device_mass_kg("falcon"));
  EXPECT_FALSE(device_mass_kg("none"));
}

TEST(HandModel, TheWorkOfTheRenderedForceIsExactlyFDotDx) {
  HandParams p = params();
  HandModel h(p, {0, 0, 0.05});
  double expected = 0;
  for (int k = 0; k < 200; ++k) {
    const Vec3 before = h.position_m();
    const Vec3 f{0.1 * std::sin(0.05 * k), 0.0, -0.5 + 0.002 * k};
    h.step({0.0, 0.0, 0.05 - 1e-5 * k}, f, 1e-3);
    expected += client::dot(f, h.position_m() - before);
  }
  EXPECT_NEAR(h.energy_delivered_j(), expected, 1e-15);
  EXPECT_GE(h.energy_in_j(), h.energy_delivered_j());
}

TEST(HandModel, WithoutForceTheHandleFollowsASlowAimAndReceivesNoEnergy) {
  HandModel h(params("relaxed"), {0, 0, 0});
  for (int k = 1; k <= 3000; ++k) h.step({0.01 * k * 1e-3, 0, 0}, {0, 0, 0}, 1e-3);  // 1 cm/s
  EXPECT_NEAR(h.position_m().x, 0.03, 0.001);  // a lag of under 1 mm at 1 cm/s
  EXPECT_NEAR(h.velocity_m_per_s().x, 0.01, 1e-4);
  EXPECT_EQ(h.energy_delivered_j(), 0.0);
}

TEST(HandModel, APushBackHoldsTheHandleAboveTheAim) {
  // A constant 1 N up against the stiff grip: the handle settles 1 N / k above the aim.
  HandParams p = params("stiff");
  HandModel h(p, {0, 0, 0});
  for (int k = 0; k < 3000; ++k) h.step({0, 0, 0}, {0, 0, 1.0}, 1e-3);
  EXPECT_NEAR(h.position_m().z, 1.0 / p.grip.stiffness_n_per_m, 1e-6);
}

TEST(HandModel, NonFiniteForceOrAimIsIgnored) {
  HandModel h(params(), {0, 0, 0});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  h.step({0, 0, 0}, {nan, 0, 0}, 1e-3);
  h.step({nan, 0, 0}, {0, 0, 0}, 1e-3);
  EXPECT_TRUE(client::is_finite(h.position_m()));
  EXPECT_EQ(h.position_m(), (Vec3{0, 0, 0}));
  EXPECT_EQ(h.energy_delivered_j(), 0.0);
}

TEST(HandModel, BadParametersAreRefusedByName) {
  auto message = [](HandParams p) {
    try {
      validate(p);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  HandParams p = params();
  p.device_mass_kg = 0;
  EXPECT_NE(message(p).find("device mass"), std::string::npos);
  p = params();
  p.grip.stiffness_n_per_m = std::numeric_limits<double>::infinity();
  EXPECT_NE(message(p).find("grip stiffness"), std::string::npos);
  p = params();
  p.grip.damping_ns_per_m = -1;
  EXPECT_NE(message(p).find("grip damping"), std::string::npos);
  p = params();
  p.substeps = 0;
  EXPECT_NE(message(p).find("substeps"), std::string::npos);
  EXPECT_EQ(message(params()), "");
  p = params();
  p.grip.mass_kg = -0.1;
  EXPECT_THROW(HandModel(p, {0, 0, 0}), std::invalid_argument);
}

Trace synthetic_break() {
  // Contact from tick 10, |F| rising 0.01 N a tick to 1.5 N at tick 160, then down to 0.3 N
  // within 10 ticks, the handle moving down 0.05 mm a tick.
  Trace t;
  for (int k = 0; k < 300; ++k) {
    TraceRow r;
    r.t_s = k * 1e-3;
    r.position_m = {0, 0, 0.05 - 5e-5 * k};
    r.contacts = k >= 10 ? 3 : 0;
    double f = 0;
    if (k >= 10 && k <= 160) f = 0.01 * (k - 10);
    if (k > 160) f = std::max(0.3, 1.5 - 0.12 * (k - 160));
    r.force_n = {0, 0, f};
    t.push_back(r);
  }
  return t;
}

TEST(Trace, FiguresFindThePeakAndTheDrop) {
  const TraceFigures f = figures(synthetic_break(), 20);
  EXPECT_NEAR(f.peak_force_n, 1.5, 1e-12);
  EXPECT_NEAR(f.peak_t_s, 0.160, 1e-12);
  EXPECT_NEAR(f.peak_depth_m, 150 * 5e-5, 1e-12);
  EXPECT_NEAR(f.largest_drop_n, 1.2, 1e-9);
  EXPECT_NEAR(f.largest_drop_share, 0.8, 1e-9);
  EXPECT_EQ(f.contact_ticks, 290u);
  // A window shorter than the fall sees less of it.
  EXPECT_LT(figures(synthetic_break(), 5).largest_drop_n, 0.7);
}

TEST(Trace, TheFirstContactEpisodeEndsWhenTheHandleIsBackAbove) {
  Trace t = synthetic_break();
  for (int k = 0; k < 200; ++k) {  // back up past the first contact's height
    TraceRow r = t.back();
    r.position_m.z += 1e-4;
    r.t_s += 1e-3;
    t.push_back(r);
  }
  const Trace ep = first_contact_episode(t);
  ASSERT_FALSE(ep.empty());
  EXPECT_EQ(ep.front().t_s, t[10].t_s);
  EXPECT_LE(ep.back().position_m.z, t[10].position_m.z);
  EXPECT_LT(ep.size(), t.size() - 10);
  EXPECT_TRUE(first_contact_episode(Trace(5)).empty());
}

TEST(Trace, CsvAndPlotsAreWrittenAndAnUnwritablePathIsAnError) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "kudaku_test_hand";
  std::filesystem::create_directories(dir);
  const Trace t = synthetic_break();
  write_csv(t, (dir / "t.csv").string());
  EXPECT_GT(std::filesystem::file_size(dir / "t.csv"), 300u * 40u);
  plot_time(t, "synthetic", (dir / "t.png").string());
  plot_force_depth(t, "synthetic", (dir / "fd.png").string());
  EXPECT_GT(std::filesystem::file_size(dir / "fd.png"), 1000u);
  EXPECT_THROW(write_csv(t, (dir / "no" / "such" / "dir.csv").string()), std::runtime_error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace kudaku::hand
