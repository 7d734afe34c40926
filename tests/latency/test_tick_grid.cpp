// The phase-lock estimator on synthetic deadline observations: it finds the true period and
// phase, follows a drifting period, ignores outliers and lost or skipped slots, and locks again
// when the grid moves.
#include "kudaku_client/tick_grid.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>

namespace kudaku::client {
namespace {

// A server grid: deadline k at t0 + k * period (period may change over time).
struct Grid {
  double t0 = 5'000'000'123.0;
  double period = 1'000'000.0;
};

// Observation error: a few microseconds, one-sided (what the tick adds before its write).
struct Noise {
  explicit Noise(unsigned seed) : rng(seed) {}
  std::mt19937_64 rng;
  std::exponential_distribution<double> small{1.0 / 4000.0};  // mean 4 us
  std::uniform_real_distribution<double> u{0.0, 1.0};
  std::uniform_real_distribution<double> big{200'000.0, 900'000.0};
  double operator()(double outlier_rate) {
    double e = small(rng);
    if (u(rng) < outlier_rate) e += big(rng);  // preempted between the step and the write
    return e;
  }
};

// The distance [ns] between the fitted deadline nearest `t` and the true one.
double phase_error(const GridFit& fit, double true_deadline) {
  const auto t = static_cast<int64_t>(std::llround(true_deadline));
  const double d = fit.deadline_of(fit.nearest_index(t));
  return d - true_deadline;
}

TEST(TickGrid, ConvergesToTheTruePeriodAndPhase) {
  Grid g;
  g.period = 1'000'000.0 + 37.0;  // 37 ppm off the nominal 1 ms
  Noise noise(1);
  TickGridEstimator est;
  EXPECT_FALSE(est.locked());
  for (int k = 0; k < 3000; ++k)
    est.add(static_cast<int64_t>(std::llround(g.t0 + k * g.period + noise(0.0))));
  ASSERT_TRUE(est.locked());
  EXPECT_NEAR(est.fit().period_ns, g.period, 5.0);
  // The phase is a low quantile of one-sided errors: within a few microseconds of the truth,
  // at or after it.
  const double e = phase_error(est.fit(), g.t0 + 3000 * g.period);
  EXPECT_GT(e, -1000.0);
  EXPECT_LT(e, 3000.0);
  EXPECT_EQ(est.outliers(), 0u);
}

TEST(TickGrid, PredictsTheNextDeadline) {
  Grid g;
  Noise noise(2);
  TickGridEstimator est;
  for (int k = 0; k < 1000; ++k)
    est.add(static_cast<int64_t>(std::llround(g.t0 + k * g.period + noise(0.0))));
  ASSERT_TRUE(est.locked());
  const GridFit& fit = est.fit();
  // Halfway between deadlines 1500 and 1501: the next one is 1501, the previous 1500.
  const auto mid = static_cast<int64_t>(g.t0 + 1500.5 * g.period);
  EXPECT_NEAR(static_cast<double>(fit.next_deadline_after(mid)), g.t0 + 1501 * g.period, 3000.0);
  EXPECT_NEAR(static_cast<double>(fit.deadline_at_or_before(mid)), g.t0 + 1500 * g.period, 3000.0);
  // Strictly after: a time equal to a fitted deadline gives the following one.
  const int64_t d = fit.next_deadline_after(mid);
  EXPECT_GT(fit.next_deadline_after(d), d);
  EXPECT_EQ(fit.deadline_at_or_before(d), d);
}

TEST(TickGrid, IgnoresOutliersLostSamplesAndSkippedSlots) {
  Grid g;
  Noise noise(3);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  TickGridEstimator est;
  int64_t k = 0;
  for (int i = 0; i < 5000; ++i) {
    k += 1;
    if (u(rng) < 0.05) k += 1;                   // a lost sample
    if (u(rng) < 0.005) k += 3;                  // slots skipped after an overrun
    est.add(static_cast<int64_t>(std::llround(g.t0 + static_cast<double>(k) * g.period + noise(0.05))));
  }
  ASSERT_TRUE(est.locked());
  EXPECT_NEAR(est.fit().period_ns, g.period, 5.0);
  const double e = phase_error(est.fit(), g.t0 + static_cast<double>(k) * g.period);
  EXPECT_GT(e, -1000.0);
  EXPECT_LT(e, 3000.0);
  // About 5 % outliers, each at least 200 us off: most are gated (those that land within the
  // gate of the next slot's deadline are not distinguishable, and the quantile ignores them).
  EXPECT_GT(est.outliers(), 100u);
  EXPECT_EQ(est.relocks(), 0u);
}

TEST(TickGrid, FollowsADriftingPeriod) {
  // The period drifts linearly from 1 ms - 100 ppm to 1 ms + 100 ppm over 20 s.
  Noise noise(5);
  TickGridEstimator est;
  double t = 1'000'000'000.0;
  const int n = 20000;
  double max_err_late = 0;
  for (int k = 0; k < n; ++k) {
    const double period = 1'000'000.0 * (1.0 - 1e-4 + 2e-4 * k / n);
    t += period;
    est.add(static_cast<int64_t>(std::llround(t + noise(0.01))));
    if (k > 3000) {
      ASSERT_TRUE(est.locked());
      EXPECT_NEAR(est.fit().period_ns, period, 30.0) << k;
      // The next deadline the fit predicts, against the true one.
      const double next_true = t + period * (1.0 + 1e-4 * 2.0 / n);
      const double next_fit = static_cast<double>(est.fit().next_deadline_after(static_cast<int64_t>(t) + 1));
      max_err_late = std::max(max_err_late, std::abs(next_fit - next_true));
    }
  }
  EXPECT_LT(max_err_late, 15'000.0);  // within 15 us all the time
  EXPECT_EQ(est.relocks(), 0u);
}

TEST(TickGrid, LocksAgainWhenTheGridMoves) {
  Grid g;
  Noise noise(6);
  TickGridEstimator est;
  for (int k = 0; k < 2000; ++k)
    est.add(static_cast<int64_t>(std::llround(g.t0 + k * g.period + noise(0.0))));
  ASSERT_TRUE(est.locked());
  // A restarted server: the same period, the phase 400 us later.
  const double t1 = g.t0 + 2000 * g.period + 400'000.0;
  for (int k = 0; k < 3000; ++k)
    est.add(static_cast<int64_t>(std::llround(t1 + k * g.period + noise(0.0))));
  EXPECT_EQ(est.relocks(), 1u);
  ASSERT_TRUE(est.locked());
  const double e = phase_error(est.fit(), t1 + 3000 * g.period);
  EXPECT_GT(e, -1000.0);
  EXPECT_LT(e, 3000.0);
}

TEST(TickGrid, NotLockedBeforeEnoughObservations) {
  TickGridConfig c;
  c.min_samples = 64;
  TickGridEstimator est(c);
  for (int k = 0; k < 63; ++k) est.add(1'000'000'000 + k * 1'000'000);
  EXPECT_FALSE(est.locked());
  est.add(1'000'000'000 + 63 * 1'000'000);
  EXPECT_TRUE(est.locked());
  EXPECT_DOUBLE_EQ(est.fit().period_ns, 1'000'000.0);
}

}  // namespace
}  // namespace kudaku::client
