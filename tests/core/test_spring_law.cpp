#include "core/spring_law.hpp"

#include <gtest/gtest.h>

namespace kudaku::core {
namespace {

constexpr double kL = 0.01;
const SpringParams kP{kL, 45.0, 0.45, 1.20};

SpringState fresh() { return SpringState{1.10, 0.0, true}; }

TEST(SpringLaw, ElasticBranchIsHookeWithK1) {
  const SpringState s = fresh();
  const ElasticForce f = elastic_force(kP, s, 1.05 * kL);
  EXPECT_EQ(f.regime, SpringRegime::kElastic);
  EXPECT_NEAR(f.tension_n, 45.0 * 0.05 * kL, 1e-15);
  EXPECT_DOUBLE_EQ(f.tangent_n_per_m, 45.0);
}

TEST(SpringLaw, CompressionIsElasticAndNeverYields) {
  SpringState s = fresh();
  const ElasticForce f = elastic_force(kP, s, 0.5 * kL);
  EXPECT_EQ(f.regime, SpringRegime::kElastic);
  EXPECT_DOUBLE_EQ(f.tension_n, 45.0 * -0.5 * kL);
  EXPECT_EQ(update_spring_state(kP, s, 0.5 * kL), SpringEvent::kNone);
  EXPECT_EQ(update_spring_state(kP, s, 0.01 * kL), SpringEvent::kNone);
  EXPECT_DOUBLE_EQ(s.yield_ratio, 1.10);
  EXPECT_DOUBLE_EQ(s.plastic_m, 0.0);
  EXPECT_TRUE(s.connected);
}

TEST(SpringLaw, PlasticBranchIsEquationTwo) {
  const SpringState s = fresh();
  const double l = 1.15 * kL;
  const ElasticForce f = elastic_force(kP, s, l);
  EXPECT_EQ(f.regime, SpringRegime::kPlastic);
  EXPECT_DOUBLE_EQ(f.tension_n, 45.0 * ((1.10 - 1.0) * kL - 0.0) + 0.45 * (l - 1.10 * kL));
  EXPECT_DOUBLE_EQ(f.tangent_n_per_m, 0.45);
}

TEST(SpringLaw, ForceIsContinuousAtTheYieldPoint) {
  const SpringState s = fresh();
  const double ly = 1.10 * kL;
  const double below = elastic_force(kP, s, ly * (1 - 1e-12)).tension_n;
  const double above = elastic_force(kP, s, ly * (1 + 1e-12)).tension_n;
  EXPECT_NEAR(below, above, 1e-10);
  EXPECT_NEAR(below, 45.0 * 0.10 * kL, 1e-10);
}

TEST(SpringLaw, HardeningMovesTheYieldPointAndKeepsTheForce) {
  SpringState s = fresh();
  const double l1 = 1.15 * kL;
  const double f_before = elastic_force(kP, s, l1).tension_n;
  ASSERT_EQ(update_spring_state(kP, s, l1), SpringEvent::kYielded);
  EXPECT_DOUBLE_EQ(s.yield_ratio, 1.15);
  EXPECT_NEAR(s.plastic_m, l1 - kL - f_before / 45.0, 1e-18);
  EXPECT_GT(s.plastic_m, 0.0);
  // The state change does not change the force at the point reached.
  const ElasticForce f_after = elastic_force(kP, s, l1);
  EXPECT_EQ(f_after.regime, SpringRegime::kElastic);
  EXPECT_NEAR(f_after.tension_n, f_before, 1e-15);
}

TEST(SpringLaw, UnloadingRunsBackAlongK1AndLeavesThePlasticSet) {
  SpringState s = fresh();
  const double l1 = 1.18 * kL;
  update_spring_state(kP, s, l1);
  const double f1 = elastic_force(kP, s, l1).tension_n;
  const double delta = 0.02 * kL;
  EXPECT_NEAR(elastic_force(kP, s, l1 - delta).tension_n, f1 - 45.0 * delta, 1e-12);
  // Unloaded (zero force) the spring is l_c longer than its natural length.
  const double unloaded = kL + s.plastic_m;
  EXPECT_NEAR(elastic_force(kP, s, unloaded).tension_n, 0.0, 1e-15);
  EXPECT_GT(unloaded, kL);
  // Unloading does not change the state.
  const SpringState before = s;
  EXPECT_EQ(update_spring_state(kP, s, unloaded), SpringEvent::kNone);
  EXPECT_EQ(s.yield_ratio, before.yield_ratio);
  EXPECT_EQ(s.plastic_m, before.plastic_m);
}

TEST(SpringLaw, ReloadingYieldsAtTheNewPoint) {
  SpringState s = fresh();
  update_spring_state(kP, s, 1.15 * kL);
  // Below the new yield point (but beyond the original one) the spring is elastic.
  EXPECT_EQ(elastic_force(kP, s, 1.12 * kL).regime, SpringRegime::kElastic);
  EXPECT_EQ(update_spring_state(kP, s, 1.12 * kL), SpringEvent::kNone);
  // Just beyond it, plastic again with slope k2.
  const ElasticForce f = elastic_force(kP, s, 1.16 * kL);
  EXPECT_EQ(f.regime, SpringRegime::kPlastic);
  const double at_new_yield = elastic_force(kP, s, 1.15 * kL).tension_n;
  EXPECT_NEAR(f.tension_n, at_new_yield + 0.45 * 0.01 * kL, 1e-12);
  EXPECT_EQ(update_spring_state(kP, s, 1.16 * kL), SpringEvent::kYielded);
  EXPECT_DOUBLE_EQ(s.yield_ratio, 1.16);
}

TEST(SpringLaw, BreakingIsPermanent) {
  SpringState s = fresh();
  EXPECT_EQ(update_spring_state(kP, s, 1.20 * kL), SpringEvent::kBroke);
  EXPECT_FALSE(s.connected);
  EXPECT_EQ(elastic_force(kP, s, kL).regime, SpringRegime::kBroken);
  EXPECT_EQ(elastic_force(kP, s, 1.5 * kL).tension_n, 0.0);
  EXPECT_EQ(spring_tension(kP, s, 0.01, 1.05 * kL, 3.0), 0.0);
  EXPECT_EQ(spring_energy(kP, s, 1.5 * kL), 0.0);
  // Back at its natural length it stays broken.
  EXPECT_EQ(update_spring_state(kP, s, kL), SpringEvent::kNone);
  EXPECT_FALSE(s.connected);
}

TEST(SpringLaw, BeyondBreakRatioTheForceIsZero) {
  const SpringState s = fresh();
  const ElasticForce f = elastic_force(kP, s, 1.25 * kL);
  EXPECT_EQ(f.regime, SpringRegime::kBroken);
  EXPECT_EQ(f.tension_n, 0.0);
}

TEST(SpringLaw, DashpotOpposesTheRateOfLengthChange) {
  const SpringState s = fresh();
  const double l = 1.02 * kL;
  const double e = elastic_force(kP, s, l).tension_n;
  // Lengthening adds tension (resists), shortening removes it: the dashpot's power -gamma v^2 <= 0.
  EXPECT_DOUBLE_EQ(spring_tension(kP, s, 0.5, l, 0.2), e + 0.5 * 0.2);
  EXPECT_DOUBLE_EQ(spring_tension(kP, s, 0.5, l, -0.2), e - 0.5 * 0.2);
}

TEST(SpringLaw, EnergyIsTheIntegralOfTheElasticForce) {
  SpringState s = fresh();
  update_spring_state(kP, s, 1.13 * kL);  // a plastic set, so both branches are offset
  for (double r : {0.6, 0.95, 1.0, 1.05, 1.12, 1.14, 1.17, 1.19}) {
    const double l = r * kL, h = 1e-9 * kL;
    const double numeric = (spring_energy(kP, s, l + h) - spring_energy(kP, s, l - h)) / (2 * h);
    EXPECT_NEAR(numeric, elastic_force(kP, s, l).tension_n, 1e-6) << "r = " << r;
  }
  EXPECT_NEAR(spring_energy(kP, s, kL + s.plastic_m), 0.0, 1e-20);
}

TEST(SpringLaw, HardeningNeverRaisesTheStoredEnergy) {
  for (double r : {1.11, 1.14, 1.19}) {
    SpringState s = fresh();
    const double before = spring_energy(kP, s, r * kL);
    update_spring_state(kP, s, r * kL);
    EXPECT_LE(spring_energy(kP, s, r * kL), before) << "r = " << r;
  }
}

}  // namespace
}  // namespace kudaku::core
