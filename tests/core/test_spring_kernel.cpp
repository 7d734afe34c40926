// The symplectic spring kernel (core/spring_kernel.hpp): the AVX2 implementation gives the same
// bits as the scalar reference for every branch (connected or not, elastic, hardening, breaking,
// no usable length), and both follow core/spring_law.hpp.
#include "core/spring_kernel.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "core/spring_law.hpp"

namespace kudaku::core {
namespace {

struct Springs {
  std::vector<Index> a, b;
  std::vector<SpringParams> params;
  std::vector<double> gamma, x, v, yield, plastic, fx, fy, fz;
  std::vector<std::uint8_t> connected;
  SpringKernelArgs args() {
    return {a.data(),     b.data(),       params.data(),    gamma.data(), x.data(), v.data(),
            yield.data(), plastic.data(), connected.data(), fx.data(),    fy.data(), fz.data()};
  }
};

// ns springs between random pairs of nm masses, with lengths from compressed to beyond breaking,
// some broken, some already hardened, two with (almost) no length.
Springs make(std::size_t ns, std::size_t nm, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Springs s;
  s.x.resize(3 * nm);
  s.v.resize(3 * nm);
  for (double& q : s.x) q = 0.01 * u(rng);
  for (double& q : s.v) q = 0.5 * u(rng);
  for (std::size_t k = 0; k < ns; ++k) {
    Index ia = static_cast<Index>(rng() % nm), ib = static_cast<Index>(rng() % nm);
    if (ia == ib) ib = (ib + 1) % static_cast<Index>(nm);
    s.a.push_back(std::min(ia, ib));
    s.b.push_back(std::max(ia, ib));
    const double xa = s.x[3 * s.a.back()], xb = s.x[3 * s.b.back()];
    const double ya = s.x[3 * s.a.back() + 1], yb = s.x[3 * s.b.back() + 1];
    const double za = s.x[3 * s.a.back() + 2], zb = s.x[3 * s.b.back() + 2];
    const double l = std::sqrt((xb - xa) * (xb - xa) + (yb - ya) * (yb - ya) + (zb - za) * (zb - za));
    // Rest lengths so that l / L spreads over [0.8, 1.2].
    const double ratio = 1.0 + 0.2 * u(rng);
    const double yp = 1.0 + 0.1 * std::abs(u(rng));
    s.params.push_back({l / ratio, 45.0 + 50.0 * std::abs(u(rng)), 0.45, yp + 0.05 + 0.1 * std::abs(u(rng))});
    s.gamma.push_back(0.01);
    s.yield.push_back(yp);
    s.plastic.push_back(rng() % 3 == 0 ? 1e-4 * std::abs(u(rng)) : 0.0);
    s.connected.push_back(rng() % 7 == 0 ? 0 : 1);
  }
  // Coincident end points: no usable direction.
  for (int k = 0; k < 3; ++k) s.x[3 * s.b[2] + k] = s.x[3 * s.a[2] + k];
  s.fx.assign(ns, -1.0);
  s.fy = s.fz = s.fx;
  return s;
}

template <class T>
bool same(const std::vector<T>& p, const std::vector<T>& q) {
  return p.size() == q.size() && std::memcmp(p.data(), q.data(), p.size() * sizeof(T)) == 0;
}

TEST(SpringKernel, Avx2GivesTheBitsOfTheScalarReference) {
  if (!cpu_has_avx2()) GTEST_SKIP() << "this CPU has no AVX2";
  for (unsigned seed = 1; seed <= 20; ++seed) {
    Springs p = make(203, 60, seed), q = p;
    std::vector<Index> bp(p.a.size()), bq(q.a.size());
    const SpringKernelCounts np = spring_kernel_scalar(p.args(), 0, static_cast<Index>(p.a.size()), bp.data());
    // Start at an odd index, as a thread's range may.
    SpringKernelCounts nq = spring_kernel_avx2(q.args(), 0, 5, bq.data());
    const SpringKernelCounts rest = spring_kernel_avx2(q.args(), 5, static_cast<Index>(q.a.size()), bq.data() + nq.breaks);
    nq.breaks += rest.breaks;
    nq.yields += rest.yields;
    ASSERT_GT(np.breaks, 0u);
    ASSERT_GT(np.yields, 0u);
    EXPECT_EQ(np.breaks, nq.breaks);
    EXPECT_EQ(np.yields, nq.yields);
    EXPECT_TRUE(same(p.fx, q.fx) && same(p.fy, q.fy) && same(p.fz, q.fz)) << "seed " << seed;
    EXPECT_TRUE(same(p.yield, q.yield) && same(p.plastic, q.plastic)) << "seed " << seed;
    EXPECT_TRUE(same(p.connected, q.connected)) << "seed " << seed;
    bp.resize(np.breaks);
    bq.resize(nq.breaks);
    EXPECT_EQ(bp, bq);
  }
}

TEST(SpringKernel, FollowsTheSpringLaw) {
  Springs p = make(400, 80, 7);
  const Springs before = p;
  std::vector<Index> br(p.a.size());
  spring_kernel_scalar(p.args(), 0, static_cast<Index>(p.a.size()), br.data());
  for (std::size_t s = 0; s < p.a.size(); ++s) {
    SpringState st{before.yield[s], before.plastic[s], before.connected[s] != 0};
    const double* xa = &p.x[3 * p.a[s]];
    const double* xb = &p.x[3 * p.b[s]];
    const double l = std::sqrt((xb[0] - xa[0]) * (xb[0] - xa[0]) + (xb[1] - xa[1]) * (xb[1] - xa[1]) +
                               (xb[2] - xa[2]) * (xb[2] - xa[2]));
    const SpringEvent ev = update_spring_state(p.params[s], st, l);
    EXPECT_EQ(p.connected[s] != 0, st.connected) << s;
    EXPECT_DOUBLE_EQ(p.yield[s], st.yield_ratio) << s;
    EXPECT_DOUBLE_EQ(p.plastic[s], st.plastic_m) << s;
    if (!st.connected || l < 1e-12) {
      EXPECT_EQ(p.fx[s], 0.0);
      continue;
    }
    // The force is eq. (1) at the mapped state (eq. (2) for a spring that just hardened) plus the
    // dashpot, along the unit vector from a to b.
    const double* va = &p.v[3 * p.a[s]];
    const double* vb = &p.v[3 * p.b[s]];
    const double ux = (xb[0] - xa[0]) / l, uy = (xb[1] - xa[1]) / l, uz = (xb[2] - xa[2]) / l;
    const double rate = ux * (vb[0] - va[0]) + uy * (vb[1] - va[1]) + uz * (vb[2] - va[2]);
    const double f = spring_tension(p.params[s], st, p.gamma[s], l, rate);
    EXPECT_NEAR(p.fx[s], f * ux, 1e-12) << s;
    EXPECT_NEAR(p.fz[s], f * uz, 1e-12) << s;
    if (ev == SpringEvent::kYielded) {
      const SpringState old{before.yield[s], before.plastic[s], true};
      EXPECT_NEAR(f - p.gamma[s] * rate, elastic_force(p.params[s], old, l).tension_n, 1e-12) << s;
    }
  }
}

}  // namespace
}  // namespace kudaku::core
