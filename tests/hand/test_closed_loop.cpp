// The promises of docs/haptics.md in the deterministic closed loop (tools/haptic_study): the hand
// model, the server's tick and the output shaper exchanging pose and force once per 1 ms tick.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "haptic_study/closed_loop.hpp"
#include "haptic_study/study.hpp"

namespace kudaku::haptics_study {
namespace {

const std::string kDemo = std::string(KUDAKU_SOURCE_DIR) + "/config/scenes/demo.yaml";
const std::string kPoke = std::string(KUDAKU_SOURCE_DIR) + "/config/scenes/poke.yaml";

// demo.yaml's block made rubber-like: firm (k1 800 N/m), no breaking at these depths, frictionless.
const std::vector<std::string> kRubber = {"materials.brittle.k1=800", "materials.brittle.k2=80",
                                          "materials.brittle.break_ratio=1.6", "materials.brittle.yield_ratio=1.3",
                                          "materials.brittle.friction_static=0", "materials.brittle.friction_dynamic=0"};

RunOptions demo_poke(const char* profile, const char* grip) {
  RunOptions o;
  o.scene = kDemo;
  o.profile = profile;
  o.grip = grip;
  o.motion = "poke";
  o.start = {0.0021, -0.0013, 0.062};
  o.target = {0.0021, -0.0013, 0.059};
  o.depth_m = 0.015;  // the hand aims 15 mm past the contact height, as scripts/demo.sh
  o.speed_m_per_s = 0.01;
  o.hold_s = 0.3;
  return o;
}

// The largest relative fall of |F| within 20 ticks, the tick it starts at, and whether springs
// broke over those ticks.
struct Drop {
  double share = 0;
  std::size_t at = 0;
  std::int64_t broken_during = 0;
};
Drop largest_drop(const hand::Trace& t, double min_force_n) {
  Drop d;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double f = client::norm(t[i].force_n);
    if (f < min_force_n) continue;
    for (std::size_t j = i + 1; j <= i + 20 && j < t.size(); ++j) {
      const double share = 1.0 - client::norm(t[j].force_n) / f;
      if (share > d.share) {
        d.share = share;
        d.at = i;
        d.broken_during = t[j].broken - t[i].broken;
      }
    }
  }
  return d;
}

TEST(ClosedLoop, TheDemoPokeBreaksTheBlockWithADropOfTheForce) {
  for (const char* profile : {"touch", "falcon"}) {
    const LoopResult r = run_once(demo_poke(profile, "stiff"));
    ASSERT_TRUE(r.finite);
    // A force a person notices before the break...
    EXPECT_GE(r.figures.peak_force_n, 1.0) << profile;
    // ... then at least 40 % less within 20 ms, while springs break.
    const Drop d = largest_drop(r.trace, 0.5 * r.figures.peak_force_n);
    EXPECT_GE(d.share, 0.4) << profile;
    EXPECT_GT(d.broken_during, 0) << profile << ": the drop must come with breaks";
    EXPECT_GE(r.broken, 20u) << profile;
    EXPECT_GE(r.fragments, 2u) << profile << ": broken into pieces";
    // Breaking is not felt as a push: the rendering took energy from the hand over the poke.
    EXPECT_LT(r.figures.energy_delivered_j, 0.0) << profile;
  }
}

TEST(ClosedLoop, TheDemoPokeIsAFirmElasticContactBeforeItBreaks) {
  const LoopResult r = run_once(demo_poke("touch", "stiff"));
  const hand::Trace ep = hand::first_contact_episode(r.trace);
  ASSERT_GT(ep.size(), 100u);
  // Rising with depth: at 4 mm below the first contact the force is already 0.5 N or more.
  const std::vector<double> d = hand::depth_below_first_contact_m(ep);
  const auto at4 = std::find_if(d.begin(), d.end(), [](double x) { return x >= 0.004; });
  ASSERT_NE(at4, d.end());
  EXPECT_GE(client::norm(ep[static_cast<std::size_t>(at4 - d.begin())].force_n), 0.5);
}

TEST(ClosedLoop, AHardPressDeliversNoNetEnergyToTheHand) {
  // 30 s pressed against the floor (poke.yaml: the paper's block on the floor, 20 mm past the
  // contact height) and into the firm rubber block, with both grips.
  struct Case {
    std::string scene;
    std::vector<std::string> overrides;
    client::Vec3 start, target;
    double depth;
  };
  const Case cases[] = {{kPoke, {}, {0, 0, 0.07}, {0, 0, 0.059}, 0.020},
                        {kDemo, kRubber, {0, 0, 0.062}, {0, 0, 0.059}, 0.006}};
  for (const Case& c : cases) {
    for (const char* grip : {"relaxed", "stiff"}) {
      RunOptions o;
      o.scene = c.scene;
      o.overrides = c.overrides;
      o.grip = grip;
      o.motion = "press";
      o.start = c.start;
      o.target = c.target;
      o.depth_m = c.depth;
      o.speed_m_per_s = 0.01;
      o.hold_s = 30.0;
      const LoopResult r = run_once(o);
      ASSERT_TRUE(r.finite) << c.scene << " " << grip;
      EXPECT_GT(r.figures.contact_ticks, 30000u) << c.scene << " " << grip;
      // The aim: at most 1 mJ net over the press; measured: the rendering takes energy.
      EXPECT_LE(r.figures.energy_delivered_j, 0.0) << c.scene << " " << grip;
      EXPECT_LE(r.figures.max_energy_delivered_j, 1e-3) << c.scene << " " << grip;
      // Nothing pumped into the bodies: the kinetic energy in the last second of the hold is no
      // larger than in the second one.
      const std::size_t approach = static_cast<std::size_t>((client::norm(c.target - c.start) + c.depth) / 0.01 * 1000);
      auto mean_ke = [&](std::size_t b) {
        double s = 0;
        for (std::size_t i = b; i < b + 1000; ++i) s += r.kinetic_j[i];
        return s / 1000;
      };
      EXPECT_LE(mean_ke(approach + 29000), 1.2 * mean_ke(approach + 1000) + 1e-9) << c.scene << " " << grip;
    }
  }
}

TEST(ClosedLoop, FreeSpaceDragIsBelowTheAim) {
  // 0.05 N RMS at 0.3 m/s, away from every body, position-commanded and with the relaxed hand.
  for (const char* grip : {"open", "relaxed"}) {
    RunOptions o;
    o.scene = kDemo;
    o.grip = grip;
    o.motion = "sweep";
    o.start = {-0.05, 0, 0.12};
    o.target = {0.05, 0, 0.12};
    o.speed_m_per_s = 0.3;
    const LoopResult r = run_once(o);
    std::size_t ticks = 0;
    const double rms = steady_rms_n(r.trace, &ticks);
    EXPECT_GT(ticks, 300u) << grip;
    EXPECT_LE(rms, 0.05) << grip;
    EXPECT_EQ(r.figures.contact_ticks, 0u) << grip;
  }
}

TEST(ClosedLoop, NoSustainedOscillationWithTheStiffGripAtTheShippedCoupling) {
  for (const char* profile : {"touch", "falcon"}) {
    for (int delay : {1, 2}) {
      RunOptions o;
      o.scene = kDemo;
      o.overrides = kRubber;
      o.profile = profile;
      o.grip = "stiff";
      o.delay_ticks = delay;
      o.motion = "press";
      o.start = {0.0021, -0.0013, 0.062};
      o.target = {0.0021, -0.0013, 0.059};
      o.depth_m = 0.004;
      o.speed_m_per_s = 0.01;
      o.hold_s = 3.0;
      o.duration_s = 3.7;
      const LoopResult r = run_once(o);
      EXPECT_GT(client::norm(r.trace.back().force_n), 0.2) << profile << " delay " << delay;
      EXPECT_LE(tail_peak_to_peak_n(r.trace, 1000), 0.02) << profile << " delay " << delay;
    }
  }
}

TEST(ClosedLoop, AStiffCouplingWithTheRelaxedGripDoesOscillate) {
  // The check above can fail: ten times the Touch's coupling stiffness rings with a relaxed hand
  // on the mass contact springs. (On the surface contact the same press does not ring: 3e-7 N
  // peak to peak over the last second.)
  RunOptions o;
  o.scene = kDemo;
  o.overrides = kRubber;
  o.overrides.push_back("contact.tool_surface=false");
  o.grip = "relaxed";
  o.coupling_stiffness = 5000;
  o.motion = "press";
  o.start = {0.0021, -0.0013, 0.062};
  o.target = {0.0021, -0.0013, 0.059};
  o.depth_m = 0.004;
  o.speed_m_per_s = 0.01;
  o.hold_s = 3.0;
  o.duration_s = 3.7;
  EXPECT_GT(tail_peak_to_peak_n(run_once(o).trace, 1000), 0.02);
}

TEST(ClosedLoop, IsDeterministic) {
  RunOptions o = demo_poke("touch", "relaxed");
  o.duration_s = 1.5;
  const LoopResult a = run_once(o), b = run_once(o);
  ASSERT_EQ(a.trace.size(), b.trace.size());
  for (std::size_t i = 0; i < a.trace.size(); ++i) {
    ASSERT_EQ(a.trace[i].force_n, b.trace[i].force_n) << i;
    ASSERT_EQ(a.trace[i].position_m, b.trace[i].position_m) << i;
  }
}

TEST(ClosedLoop, BadSetupsAreRefused) {
  RunOptions o = demo_poke("touch", "stiff");
  o.profile = "tesla";
  EXPECT_THROW(run_once(o), std::invalid_argument);
  o = demo_poke("touch", "limp");
  EXPECT_THROW(run_once(o), std::invalid_argument);
  o = demo_poke("touch", "stiff");
  o.delay_ticks = -1;
  EXPECT_THROW(run_once(o), std::invalid_argument);
  o = demo_poke("touch", "stiff");
  o.motion = "sweep";
  o.speed_m_per_s = 0.1;
  EXPECT_NO_THROW(run_once(o));  // a sweep of one cycle has a finite duration
}

// The capsule's surface contact (docs/haptics.md, "Surface contact"): the stylus slid across the
// firm block's flat top at constant height feels a flat face, where the mass contact springs felt
// a washboard of the lattice's period (107 % peak to peak).
double sweep_ripple(bool surface, double speed, double* mean = nullptr) {
  RunOptions o;
  o.scene = kDemo;
  o.overrides = kRubber;
  o.overrides.push_back(std::string("contact.tool_surface=") + (surface ? "true" : "false"));
  o.overrides.push_back("bodies.tool.position=[-0.015,-0.0013,0.056]");
  o.grip = "open";
  o.motion = "sweep";
  o.start = {-0.015, -0.0013, 0.056};
  o.target = {0.015, -0.0013, 0.056};
  o.speed_m_per_s = speed;
  const LoopResult r = run_once(o);
  double lo = 1e9, hi = -1e9, sum = 0;
  std::size_t n = 0;
  for (const hand::TraceRow& row : r.trace) {
    const double x = row.reference_m.x;
    if (x > 0.008 && n > 0) break;  // the first pass only
    if (x < -0.008 || x > 0.008) continue;
    lo = std::min(lo, row.force_n.z);
    hi = std::max(hi, row.force_n.z);
    sum += row.force_n.z;
    ++n;
  }
  EXPECT_GT(n, 100u);
  EXPECT_EQ(r.broken, 0u);
  const double m = sum / static_cast<double>(n);
  if (mean) *mean = m;
  return (hi - lo) / m;
}

TEST(ClosedLoop, AFlatFaceFeelsFlatWithTheSurfaceContact) {
  double mean = 0;
  EXPECT_LT(sweep_ripple(true, 0.01, &mean), 0.05);  // measured 2.4 %
  EXPECT_GT(mean, 0.1);
  EXPECT_LT(sweep_ripple(true, 0.1), 0.06);          // measured 5.0 %
  // The check can fail: the mass contact springs' washboard.
  EXPECT_GT(sweep_ripple(false, 0.01), 0.5);
}

// A firm press with the surface contact, centred, off-centre, over an edge and over a corner:
// it reaches the device's clamp with nothing broken, and the first fall of 30 % within 20 ms comes
// above 2.3 N (with the mass springs: 1.17 N at the corner to 2.63 N). Centred and off-centre
// there is no fall at all; over an edge or a corner the frictionless capsule slides off sideways
// (docs/haptics.md, "Surface contact").
double first_collapse_n(const hand::Trace& t) {
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double f = client::norm(t[i].force_n);
    if (f < 0.2) continue;
    for (std::size_t j = i + 1; j <= i + 20 && j < t.size(); ++j) {
      if (client::norm(t[j].force_n) < 0.7 * f) return f;
    }
  }
  return 1e9;
}

TEST(ClosedLoop, AFirmPressHoldsLongerWithTheSurfaceContact) {
  const double spots[][2] = {{0.0021, -0.0013}, {0.0025, 0.0014}, {0.027, 0.0014}, {0.027, 0.021}};
  for (const auto& xy : spots) {
    RunOptions o;
    o.scene = kDemo;
    o.overrides = kRubber;
    o.overrides.push_back("contact.tool_surface=true");
    o.profile = "touch";
    o.grip = "open";
    o.motion = "poke";
    o.start = {xy[0], xy[1], 0.062};
    o.target = {xy[0], xy[1], 0.059};
    o.depth_m = 0.035;
    o.speed_m_per_s = 0.005;
    o.hold_s = 0.2;
    const LoopResult r = run_once(o);
    std::size_t clamp = r.trace.size();
    for (std::size_t i = 0; i < r.trace.size() && clamp == r.trace.size(); ++i) {
      if (client::norm(r.trace[i].force_n) >= 3.29) clamp = i;
    }
    ASSERT_LT(clamp, r.trace.size()) << xy[0] << " " << xy[1] << ": the press must reach the clamp";
    EXPECT_EQ(r.trace[clamp].broken, 0) << xy[0] << " " << xy[1];
    EXPECT_GT(first_collapse_n(r.trace), 2.3) << xy[0] << " " << xy[1];
    if (&xy - spots < 2) {
      // Centred and off-centre: no fall at all, up to the clamp and held there (the capsule
      // carried by the handle's rigid fit; with the affine fit of all the stylus's masses the
      // force fell by a third at 2.66 N).
      EXPECT_EQ(first_collapse_n(r.trace), 1e9) << xy[0] << " " << xy[1];
      EXPECT_EQ(r.broken, 0u) << xy[0] << " " << xy[1];
    }
  }
}

// Friction (docs/haptics.md, "Friction"): slid across the firm block's flat top at constant
// height, position-commanded, the force against the motion over the normal force is mu_d within
// 5 % (measured 0.194 and 0.595 on the Touch); in the relaxed hand over closed back-and-forth
// slides the hand gets no energy after the first cycle (measured -4.26 mJ), while the
// frictionless face gives next to no sideways force.
RunOptions friction_slide(double mu_s, double mu_d, const char* grip, double x) {
  RunOptions o;
  o.scene = kDemo;
  o.overrides = kRubber;
  o.overrides.push_back("contact.tool_surface=true");
  o.overrides.push_back("materials.brittle.friction_static=" + std::to_string(mu_s));
  o.overrides.push_back("materials.brittle.friction_dynamic=" + std::to_string(mu_d));
  o.grip = grip;
  o.motion = "sweep";
  o.start = {-x, -0.0013, 0.056};
  o.target = {x, -0.0013, 0.056};
  o.speed_m_per_s = 0.01;
  return o;
}

TEST(ClosedLoop, FrictionSlidesAtTheDynamicCoefficientAndTakesEnergy) {
  for (const double mu : {0.2, 0.6}) {
    const LoopResult r = run_once(friction_slide(1.25 * mu, mu, "open", 0.015));
    const SlideFigures f = slide_figures(r.trace);
    ASSERT_GT(f.ticks, 1000u);
    EXPECT_NEAR(f.ratio, mu, 0.05 * mu);
    EXPECT_EQ(r.broken, 0u);
  }
  EXPECT_LT(std::abs(slide_figures(run_once(friction_slide(0, 0, "open", 0.015)).trace).ratio), 0.02);
  RunOptions closed = friction_slide(0.6, 0.3, "relaxed", 0.01);
  closed.cycles = 3;
  const SlideFigures c = slide_figures(run_once(closed).trace);
  ASSERT_TRUE(c.later_cycles);
  EXPECT_LT(c.later_cycles_energy_j, -1e-3);
}

// Beyond the clamp: the coupling saturates at the device's clamp, so a hand that goes on 60 mm
// past the contact (Falcon, stiff grip) presses the firm block with 8 N and no more, nothing
// breaks and the tool is not driven through it.
TEST(ClosedLoop, APressPastTheFalconsClampHoldsThereWithoutBreaking) {
  RunOptions o;
  o.scene = kDemo;
  o.overrides = kRubber;
  o.profile = "falcon";
  o.grip = "stiff";
  o.motion = "poke";
  o.start = {0.0025, 0.0014, 0.062};
  o.target = {0.0025, 0.0014, 0.059};
  o.depth_m = 0.06;
  o.speed_m_per_s = 0.005;
  o.hold_s = 0.2;
  const LoopResult r = run_once(o);
  EXPECT_NEAR(r.figures.peak_force_n, 8.0, 1e-6);
  EXPECT_EQ(first_collapse_n(r.trace), 1e9);
  EXPECT_EQ(r.broken, 0u);
  EXPECT_LT(r.body_kinetic_max_j, 1e-5);
}

}  // namespace
}  // namespace kudaku::haptics_study
