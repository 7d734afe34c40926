// The adaptive lead on simulated command delays: every command needs some lead (its wake-up,
// write and transport minus the server's wake-up) drawn from a distribution like the one measured
// on the shared development VM (a narrow bulk near 50 us, a few moderate delays, rare stalls no
// lead covers); it makes its tick when its lead is at least that. Bounded by counts of outcomes,
// with fixed seeds: nothing here depends on the machine's timing.
#include "kudaku_client/lead_controller.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <deque>
#include <random>
#include <vector>

namespace kudaku::client {
namespace {

constexpr double kUs = 1000.0;

// The lead [ns] a command needs.
struct Delays {
  double shift_ns = 0;        // added to the bulk and the moderate delays
  double stall_ratio = 0.02;  // uniform 300 us .. 3 ms: no lead in range covers them
  double moderate_ratio = 0.05;  // uniform 60 .. 250 us
  std::mt19937_64 rng;
  explicit Delays(uint64_t seed) : rng(seed) {}
  double operator()() {
    const double u = std::uniform_real_distribution<double>(0, 1)(rng);
    if (u < stall_ratio) return std::uniform_real_distribution<double>(300 * kUs, 3000 * kUs)(rng);
    if (u < stall_ratio + moderate_ratio)
      return shift_ns + std::uniform_real_distribution<double>(60 * kUs, 250 * kUs)(rng);
    return shift_ns + 45 * kUs + std::gamma_distribution<double>(2.0, 4 * kUs)(rng);
  }
};

// The expected pose age J(lead) = lead + period * P(miss) of a delay model, and its minimum,
// from a large sample of it.
struct CostCurve {
  std::vector<double> sorted;
  CostCurve(Delays d, int n = 200'000) {
    sorted.reserve(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) sorted.push_back(d());
    std::sort(sorted.begin(), sorted.end());
  }
  double miss(double lead) const {
    const auto it = std::upper_bound(sorted.begin(), sorted.end(), lead);
    return static_cast<double>(sorted.end() - it) / static_cast<double>(sorted.size());
  }
  double cost(double lead) const { return lead + 1e6 * miss(lead); }
  double best_lead() const {
    double best = 0, best_cost = 1e18;
    for (double l = 20 * kUs; l <= 500 * kUs; l += 1 * kUs)
      if (cost(l) < best_cost) best_cost = cost(l), best = l;
    return best;
  }
};

// Sends `n` commands through the controller; each outcome reaches it `lag` commands later, as
// the feedback of a tick arrives after the next command or two have been sent. Returns the
// centre lead after each outcome.
std::vector<double> run(LeadController& c, Delays& d, int n, uint64_t& seq, int lag = 2) {
  std::vector<double> leads;
  leads.reserve(static_cast<std::size_t>(n));
  std::deque<std::pair<int, bool>> pending;
  for (int i = 0; i < n; ++i) {
    const int arm = c.arm_of(++seq);
    const bool made = d() <= static_cast<double>(c.lead_for(arm));
    pending.emplace_back(arm, made);
    if (static_cast<int>(pending.size()) > lag) {
      c.record(pending.front().first, pending.front().second);
      pending.pop_front();
      leads.push_back(static_cast<double>(c.lead_ns()));
    }
  }
  return leads;
}

double mean_of_last(const std::vector<double>& v, std::size_t n) {
  double s = 0;
  for (std::size_t i = v.size() - n; i < v.size(); ++i) s += v[i];
  return s / static_cast<double>(n);
}

TEST(LeadController, ConvergesNearTheLeadOfLeastPoseAge) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    const CostCurve curve{Delays(1000 + seed)};
    const double best = curve.best_lead();
    ASSERT_GT(best, 50 * kUs);  // the model's optimum: just above its bulk
    ASSERT_LT(best, 90 * kUs);
    Delays d(seed);
    LeadController c;  // starts at 200 us
    uint64_t seq = 0;
    const std::vector<double> leads = run(c, d, 30'000, seq);
    const double settled = mean_of_last(leads, 10'000);
    EXPECT_GT(settled, best - 15 * kUs);
    EXPECT_LT(settled, best + 60 * kUs);
    // What matters is the pose age: within 40 us of the best possible, far from 200 us's.
    EXPECT_LT(curve.cost(settled), curve.cost(best) + 40 * kUs);
    EXPECT_LT(curve.cost(settled), curve.cost(200 * kUs) - 40 * kUs);
    // Not a single excursion beyond the moderate delays in the settled part.
    EXPECT_LT(*std::max_element(leads.end() - 10'000, leads.end()), 250 * kUs);
  }
}

TEST(LeadController, ComesDownFromALongLead) {
  Delays d(7);
  LeadConfig cfg;
  cfg.initial_ns = 500'000;
  LeadController c(cfg);
  uint64_t seq = 0;
  const std::vector<double> leads = run(c, d, 8'000, seq);
  // Flat cost above the moderate delays: trimmed by about step_ns (120 ns) per outcome.
  EXPECT_LT(leads[1999], 330 * kUs);
  EXPECT_LT(mean_of_last(leads, 2000), 160 * kUs);
}

TEST(LeadController, BacksOffWhenTheDelaysGrow) {
  Delays d(11);
  LeadController c;
  uint64_t seq = 0;
  (void)run(c, d, 15'000, seq);
  const double before = static_cast<double>(c.lead_ns());
  EXPECT_LT(before, 150 * kUs);
  d.shift_ns = 150 * kUs;  // the machine got busier: every command needs 150 us more
  const CostCurve shifted{[] { Delays s(12); s.shift_ns = 150 * kUs; return s; }()};
  const std::vector<double> after = run(c, d, 15'000, seq);
  // Within 1000 outcomes (a second at 1 kHz) it is above the new bulk; it settles near the new
  // optimum.
  EXPECT_GT(after[999], before + 100 * kUs);
  const double settled = mean_of_last(after, 5'000);
  EXPECT_GT(settled, shifted.best_lead() - 15 * kUs);
  EXPECT_LT(settled, shifted.best_lead() + 60 * kUs);
  // And when the load goes, it trims again.
  d.shift_ns = 0;
  const std::vector<double> relaxed = run(c, d, 15'000, seq);
  EXPECT_LT(mean_of_last(relaxed, 5'000), 150 * kUs);
}

TEST(LeadController, StallsThatNoLeadCoversDoNotMoveIt) {
  // A fifth of the commands are held up for 0.3 .. 3 ms, far beyond any sensible lead: a
  // controller that backs off on every miss would run to its maximum.
  Delays d(21);
  d.stall_ratio = 0.20;
  LeadController c;
  uint64_t seq = 0;
  const std::vector<double> leads = run(c, d, 30'000, seq);
  const CostCurve curve{[] { Delays s(22); s.stall_ratio = 0.20; return s; }()};
  EXPECT_GT(c.missed(), 5'000u);  // they were there
  const double settled = mean_of_last(leads, 10'000);
  EXPECT_LT(settled, curve.best_lead() + 100 * kUs);
  EXPECT_LT(*std::max_element(leads.begin() + 5'000, leads.end()), 350 * kUs);
  EXPECT_LT(c.lead_ns(), c.config().max_ns);
}

TEST(LeadController, RisesFromBelowTheBulk) {
  // Every command needs 150 .. 160 us; it starts at 30 us, where both probes miss everything.
  LeadConfig cfg;
  cfg.initial_ns = 30'000;
  LeadController c(cfg);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> need(150 * kUs, 160 * kUs);
  uint64_t seq = 0;
  int first_above = -1;
  for (int i = 0; i < 5000; ++i) {
    const int arm = c.arm_of(++seq);
    c.record(arm, need(rng) <= static_cast<double>(c.lead_for(arm)));
    if (first_above < 0 && c.lead_ns() > 150'000) first_above = i;
  }
  ASSERT_GE(first_above, 0);
  // At the full back-off rate (8 steps of 120 ns) 120 us take 125 outcomes, plus the moving
  // average's lag.
  EXPECT_LT(first_above, 600);
  EXPECT_GT(c.below_bulk(), 0u);
  EXPECT_GT(c.lead_ns(), 150'000);
  EXPECT_LT(c.lead_ns(), 260'000);
}

TEST(LeadController, TrimsToTheMinimumWhileEveryCommandMakesIt) {
  LeadController c;  // 200 us, step 120 ns, min 20 us, probe 30 us
  // It moves once both arms have an outcome: from then on by one step per outcome.
  uint64_t first_both = 1;
  while (c.arm_of(first_both + 1) == c.arm_of(1)) ++first_both;
  ++first_both;  // the seq at which the second arm is first seen
  uint64_t seq = 0;
  for (int i = 0; i < 1000; ++i) c.record(c.arm_of(++seq), true);
  EXPECT_EQ(c.lead_ns(), 200'000 - static_cast<int64_t>(1000 - first_both + 1) * 120);
  for (int i = 0; i < 600; ++i) c.record(c.arm_of(++seq), true);
  EXPECT_EQ(c.lead_ns(), 20'000);
  EXPECT_EQ(c.made(), 1600u);
  EXPECT_EQ(c.missed(), 0u);
  EXPECT_EQ(c.lead_for(-1), 0);  // 20 - 30 us: never negative
  EXPECT_EQ(c.lead_for(+1), 50'000);
}

TEST(LeadController, StaysWithinItsClampsWhateverTheOutcomes) {
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    LeadController c;
    uint64_t seq = 0;
    const double p_miss = std::uniform_real_distribution<double>(0, 1)(rng);
    for (int i = 0; i < 5000; ++i) {
      const int arm = c.arm_of(++seq);
      // Adversarial: misses on the longer probe as often as on the shorter, or more.
      const bool miss = std::uniform_real_distribution<double>(0, 1)(rng) < p_miss * (arm > 0 ? 1.2 : 1.0);
      c.record(arm, !miss);
      ASSERT_GE(c.lead_ns(), c.config().min_ns);
      ASSERT_LE(c.lead_ns(), c.config().max_ns);
      ASSERT_GE(c.lead_for(arm), 0);
    }
  }
}

TEST(LeadController, AFixedLeadNeverMoves) {
  LeadConfig cfg;
  cfg.probe_ns = 0;
  cfg.initial_ns = 120'000;
  LeadController c(cfg);
  uint64_t seq = 0;
  for (int i = 0; i < 1000; ++i) {
    EXPECT_EQ(c.arm_of(++seq), 0);
    c.record(0, i % 3 != 0);
  }
  EXPECT_EQ(c.lead_ns(), 120'000);
  EXPECT_EQ(c.lead_for(0), 120'000);
  EXPECT_EQ(c.made() + c.missed(), 1000u);
  EXPECT_NEAR(c.miss_ratio(0), 1.0 / 3.0, 0.05);
}

TEST(LeadController, ProbesBothArmsEvenly) {
  LeadController c;
  int longer = 0, runs = 0, prev = 0;
  for (uint64_t seq = 1; seq <= 10'000; ++seq) {
    const int a = c.arm_of(seq);
    ASSERT_TRUE(a == 1 || a == -1);
    longer += a > 0;
    runs += a != prev;
    prev = a;
  }
  EXPECT_NEAR(longer, 5000, 250);
  EXPECT_NEAR(runs, 5000, 300);  // no alternating or blocked pattern
  EXPECT_EQ(c.arm_of(77), c.arm_of(77));
}

TEST(LeadController, ClampsItsConfiguration) {
  LeadConfig cfg;
  cfg.min_ns = 300'000;
  cfg.max_ns = 100'000;  // below min: raised to it
  cfg.initial_ns = 50'000;
  cfg.window = 0;
  LeadController c(cfg);
  EXPECT_EQ(c.config().max_ns, 300'000);
  EXPECT_EQ(c.lead_ns(), 300'000);
  EXPECT_EQ(c.config().window, 1u);
}

}  // namespace
}  // namespace kudaku::client
