// The symplectic kernels: the spring kernel (core/spring_kernel.hpp) and the mass kernel
// (core/mass_kernel.hpp). Their AVX2 implementations give the same bits as the scalar references
// for every branch (connected or not, elastic, hardening, breaking, no usable length; held or free,
// floor, drives, tool forces), and the spring kernel follows core/spring_law.hpp. The contact list
// build's search (core/contact_kernel.hpp) gives the same pairs on both of its paths.
#include "core/spring_kernel.hpp"

#include "core/contact_kernel.hpp"
#include "core/mass_kernel.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "core/spring_law.hpp"

namespace kudaku::core {
namespace {

struct Springs {
  std::vector<Index> a, b;
  std::vector<SpringParams> params;
  std::vector<double> gamma, x, v, yield, plastic, force;
  std::vector<std::uint8_t> connected;
  SpringKernelArgs args() {
    return {a.data(),     b.data(),       params.data(),    gamma.data(), x.data(), v.data(),
            yield.data(), plastic.data(), connected.data(), force.data()};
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
  s.force.assign(4 * ns, -1.0);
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
    EXPECT_TRUE(same(p.force, q.force)) << "seed " << seed;
    EXPECT_TRUE(same(p.yield, q.yield) && same(p.plastic, q.plastic)) << "seed " << seed;
    EXPECT_TRUE(same(p.connected, q.connected)) << "seed " << seed;
    bp.resize(np.breaks);
    bq.resize(nq.breaks);
    EXPECT_EQ(bp, bq);
  }
}

// A body's springs share their parameters: the kernels then take them broadcast
// (SpringKernelArgs::uniform_params), with the bits of reading them per spring.
TEST(SpringKernel, BroadcastParametersGiveTheBitsOfPerSpringOnes) {
  for (unsigned seed = 1; seed <= 20; ++seed) {
    Springs p = make(203, 60, seed);
    const SpringParams shared{0.01, 45.0, 0.45, 1.3};
    for (SpringParams& sp : p.params) sp = shared;
    Springs q = p, r = p;
    std::vector<Index> bp(p.a.size()), bq(q.a.size()), br(r.a.size());
    const auto ns = static_cast<Index>(p.a.size());
    const SpringKernelCounts np = spring_kernel_scalar(p.args(), 0, ns, bp.data());
    SpringKernelArgs aq = q.args(), ar = r.args();
    aq.uniform_params = ar.uniform_params = &shared;
    aq.uniform_gamma = ar.uniform_gamma = 0.01;
    aq.params = ar.params = nullptr;  // never read
    aq.gamma = ar.gamma = nullptr;
    const SpringKernelCounts nq = spring_kernel_scalar(aq, 0, ns, bq.data());
    ASSERT_GT(np.breaks, 0u);
    ASSERT_GT(np.yields, 0u);
    EXPECT_EQ(np.breaks, nq.breaks);
    EXPECT_EQ(np.yields, nq.yields);
    EXPECT_TRUE(same(p.force, q.force) && same(p.yield, q.yield) && same(p.plastic, q.plastic)) << "seed " << seed;
    if (cpu_has_avx2()) {
      SpringKernelCounts nr = spring_kernel_avx2(ar, 0, 5, br.data());
      const SpringKernelCounts rest = spring_kernel_avx2(ar, 5, ns, br.data() + nr.breaks);
      nr.breaks += rest.breaks;
      nr.yields += rest.yields;
      EXPECT_EQ(np.breaks, nr.breaks);
      EXPECT_EQ(np.yields, nr.yields);
      EXPECT_TRUE(same(p.force, r.force) && same(p.yield, r.yield) && same(p.plastic, r.plastic)) << "seed " << seed;
      EXPECT_TRUE(same(p.connected, r.connected)) << "seed " << seed;
    }
  }
}

// The return mapping is idempotent: a second pass at the same positions hardens and breaks
// nothing and leaves the state's bits as they are.
TEST(SpringKernel, ASecondPassAtTheSameLengthsChangesNothing) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    Springs p = make(301, 70, seed);
    std::vector<Index> br(p.a.size());
    const SpringKernelCounts first = spring_kernel_scalar(p.args(), 0, static_cast<Index>(p.a.size()), br.data());
    ASSERT_GT(first.yields, 0u);
    const Springs after = p;
    const SpringKernelCounts second = spring_kernel_scalar(p.args(), 0, static_cast<Index>(p.a.size()), br.data());
    EXPECT_EQ(second.yields, 0u);
    EXPECT_EQ(second.breaks, 0u);
    EXPECT_TRUE(same(p.yield, after.yield) && same(p.plastic, after.plastic) && same(p.force, after.force));
    if (cpu_has_avx2()) {
      const SpringKernelCounts third = spring_kernel_avx2(p.args(), 0, static_cast<Index>(p.a.size()), br.data());
      EXPECT_EQ(third.yields, 0u);
      EXPECT_TRUE(same(p.yield, after.yield) && same(p.plastic, after.plastic));
    }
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
      EXPECT_EQ(p.force[4 * s], 0.0);
      continue;
    }
    // The force is eq. (1) at the mapped state (eq. (2) for a spring that just hardened) plus the
    // dashpot, along the unit vector from a to b.
    const double* va = &p.v[3 * p.a[s]];
    const double* vb = &p.v[3 * p.b[s]];
    const double ux = (xb[0] - xa[0]) / l, uy = (xb[1] - xa[1]) / l, uz = (xb[2] - xa[2]) / l;
    const double rate = ux * (vb[0] - va[0]) + uy * (vb[1] - va[1]) + uz * (vb[2] - va[2]);
    const double f = spring_tension(p.params[s], st, p.gamma[s], l, rate);
    EXPECT_NEAR(p.force[4 * s], f * ux, 1e-12) << s;
    EXPECT_NEAR(p.force[4 * s + 2], f * uz, 1e-12) << s;
    EXPECT_EQ(p.force[4 * s + 3], 0.0);
    if (ev == SpringEvent::kYielded) {
      const SpringState old{before.yield[s], before.plastic[s], true};
      EXPECT_NEAR(f - p.gamma[s] * rate, elastic_force(p.params[s], old, l).tension_n, 1e-12) << s;
    }
  }
}

// Masses with random springs (as adjacency), held or free, some below the floor, some driven, with
// tool forces; the same run through both mass kernels.
TEST(MassKernel, Avx2GivesTheBitsOfTheScalarReference) {
  if (!cpu_has_avx2()) GTEST_SKIP() << "this CPU has no AVX2";
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Index n = 97, ns = 400;
  std::vector<double> force(4 * ns), inv_mass(n), free_dof(n), list_pos(3 * n), ext(3 * n), x(3 * n), v(3 * n);
  std::vector<Index> sa(ns), sb(ns);
  std::vector<Index> mass_block(n);
  for (Index s = 0; s < ns; ++s) {
    sa[s] = static_cast<Index>(rng() % n);
    sb[s] = (sa[s] + 1 + static_cast<Index>(rng() % (n - 1))) % n;
    for (int j = 0; j < 3; ++j) force[4 * s + j] = 1e-3 * u(rng);
  }
  // CSR adjacency: a-side springs, then b-side, as Model::adj_*.
  std::vector<Index> off(n + 1, 0), aend(n), adj;
  for (Index i = 0; i < n; ++i) {
    off[i] = static_cast<Index>(adj.size());
    for (Index s = 0; s < ns; ++s) if (sa[s] == i) adj.push_back(s);
    aend[i] = static_cast<Index>(adj.size());
    for (Index s = 0; s < ns; ++s) if (sb[s] == i) adj.push_back(s);
  }
  off[n] = static_cast<Index>(adj.size());
  std::vector<Index> body(n);
  for (Index i = 0; i < n; ++i) {
    inv_mass[i] = 1e4 * (1.0 + 0.1 * u(rng));
    free_dof[i] = rng() % 9 == 0 ? 0.0 : 1.0;
    mass_block[i] = rng() % 3 == 0 ? ~Index{0} : static_cast<Index>(rng() % 5);
    body[i] = i % 2;
    for (int j = 0; j < 3; ++j) {
      x[3 * i + j] = 0.01 * u(rng);
      v[3 * i + j] = 0.5 * u(rng);
      list_pos[3 * i + j] = x[3 * i + j] + 1e-3 * u(rng);
      ext[3 * i + j] = 1e-3 * u(rng);
    }
  }
  const std::uint8_t com[2] = {1, 0};
  const double dv[6] = {0.01, -0.02, 0.03, 0, 0, 0};
  auto fresh_bounds = [] {
    std::vector<double> b(8 * 5);
    for (std::size_t k = 0; k < b.size(); k += 8) {
      for (int j = 0; j < 4; ++j) {
        b[k + j] = std::numeric_limits<double>::infinity();
        b[k + 4 + j] = -std::numeric_limits<double>::infinity();
      }
    }
    return b;
  };
  std::vector<double> b1 = fresh_bounds(), b2 = fresh_bounds();
  auto args = [&](std::vector<double>& X, std::vector<double>& V, std::vector<double>& E, std::vector<double>& B) {
    MassKernelArgs a{};
    a.spring_force = force.data();
    a.adj_offset = off.data();
    a.adj_a_end = aend.data();
    a.adj_spring = adj.data();
    a.inv_mass = inv_mass.data();
    a.free_dof = free_dof.data();
    a.mass_block = mass_block.data();
    a.block_bounds = B.data();
    a.list_position = list_pos.data();
    a.body_of_mass = body.data();
    a.body_com_driven = com;
    a.body_drive_dv = dv;
    a.ext_force = E.data();
    a.x = X.data();
    a.v = V.data();
    a.h = 2.5e-4;
    a.hg[0] = 0.0;
    a.hg[1] = 0.0;
    a.hg[2] = -2.5e-4 * 9.81;
    a.gravity = true;
    a.floor = true;
    a.floor_z = 0.0;  // about half the masses are below it
    return a;
  };
  std::vector<double> x1 = x, v1 = v, e1 = ext, x2 = x, v2 = v, e2 = ext;
  MassKernelOut o1, o2;
  mass_kernel_scalar(args(x1, v1, e1, b1), 0, n, o1);
  mass_kernel_avx2(args(x2, v2, e2, b2), 0, 13, o2);  // in two ranges, as threads would
  mass_kernel_avx2(args(x2, v2, e2, b2), 13, n, o2);
  EXPECT_TRUE(same(x1, x2));
  EXPECT_TRUE(same(v1, v2));
  EXPECT_TRUE(same(e1, e2));
  EXPECT_EQ(o1.floor_hits, o2.floor_hits);
  EXPECT_GT(o1.floor_hits, 10u);
  for (std::size_t k = 0; k < b1.size(); ++k) {
    if (k % 4 != 3) EXPECT_EQ(b1[k], b2[k]) << k;
  }
  EXPECT_LT(b1[0], b1[4]);  // block 0 holds masses
  for (double q : e1) EXPECT_EQ(q, 0.0);  // tool forces are consumed
}

}  // namespace
}  // namespace kudaku::core

namespace kudaku::core {
namespace {

// The contact list build's search (core/contact_kernel.hpp): the AVX2 path, with the candidate's
// joined neighbours hidden, gives the same pairs in the same order as the portable path's hits
// with the joined ones dropped; runs of every length from 0 (a run's last lanes and the padding
// past the last entry, which lies right at the candidate, are masked), entries at exactly the
// pair radius, and a list that runs full.
TEST(ContactKernel, Avx2GivesThePairsOfThePortablePath) {
  if (!cpu_has_avx2()) GTEST_SKIP() << "this CPU has no AVX2";
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> pos(0.0, 2.5);
  constexpr Index kEntries = 240, kMasses = 400;
  const double r2 = 1.0;
  std::vector<double> X(kEntries + 4), Y(kEntries + 4), Z(kEntries + 4);
  std::vector<Index> smass(kEntries + 4), place(kMasses, kEntries + 3);
  std::vector<Index> ids(kMasses);
  for (Index q = 0; q < kMasses; ++q) ids[q] = q;
  std::shuffle(ids.begin(), ids.end(), rng);
  for (Index k = 0; k < kEntries; ++k) {
    X[k] = pos(rng);
    Y[k] = pos(rng);
    Z[k] = pos(rng);
    smass[k] = ids[k];
    place[ids[k]] = k;
  }
  int checked = 0, full = 0;
  std::size_t pairs_seen = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const Index se = std::uniform_int_distribution<Index>(0, kEntries - 60)(rng);
    // The padding past the last entry sits on the candidate: within reach unless masked.
    for (Index k = kEntries; k < kEntries + 4; ++k) {
      X[k] = X[se];
      Y[k] = Y[se];
      Z[k] = Z[se];
      smass[k] = ids[kEntries + (k - kEntries)];
    }
    // An entry at exactly the pair radius along x (within reach: d2 <= r2).
    const Index exact = se + 1 + (trial % 5);
    X[exact] = X[se] + 1.0;
    Y[exact] = Y[se];
    Z[exact] = Z[se];
    ContactRuns runs;
    Index at = se + 1;
    for (int r = 0; r < 5; ++r) {
      runs.begin[r] = at;
      const Index len = std::uniform_int_distribution<Index>(0, r == 4 ? 20 : 9)(rng);
      runs.end[r] = std::min<Index>(kEntries, at + len);
      at = runs.end[r] + std::uniform_int_distribution<Index>(0, 3)(rng);
      at = std::min<Index>(at, kEntries);
    }
    if (trial % 7 == 0) runs.end[4] = kEntries;  // a run up to the last entry
    const Index i = smass[se];
    // Joined neighbours: some masses in the runs, some not sorted at all.
    std::vector<std::uint8_t> joined(kMasses, 0);
    for (int q = 0; q < 12; ++q) joined[ids[std::uniform_int_distribution<Index>(0, kMasses - 1)(rng)]] = 1;
    for (int q = 0; q < 6; ++q) joined[smass[se + 1 + static_cast<Index>(q)]] = static_cast<std::uint8_t>(q % 2);
    // The portable path.
    std::vector<Index> hits(kEntries + 4);
    const Index nh = contact_hits_sse2(X.data(), Y.data(), Z.data(), runs, X[se], Y[se], Z[se], r2, hits.data());
    std::vector<IndexPair> want;
    for (Index q = 0; q < nh; ++q) {
      const Index j = smass[hits[q]];
      if (!joined[j]) want.push_back(ordered_pair(i, j));
    }
    // The AVX2 path, joined neighbours hidden.
    std::vector<double> hidden = X;
    for (Index j = 0; j < kMasses; ++j) {
      if (joined[j] && place[j] < kEntries) hidden[place[j]] = std::numeric_limits<double>::max();
    }
    std::vector<IndexPair> got(want.size() + 8, IndexPair{kMasses, kMasses});
    const std::size_t n = contact_pairs_avx2(hidden.data(), Y.data(), Z.data(), smass.data(), runs, i, X[se],
                                             Y[se], Z[se], r2, got.data(), 3, got.size());
    ASSERT_EQ(n, want.size() + 3) << "trial " << trial;
    for (std::size_t q = 0; q < want.size(); ++q) {
      ASSERT_EQ(got[3 + q].a, want[q].a) << "trial " << trial << ", pair " << q;
      ASSERT_EQ(got[3 + q].b, want[q].b) << "trial " << trial << ", pair " << q;
      ASSERT_LT(got[3 + q].a, got[3 + q].b);
    }
    // A list with room for all but the last pair: full, and what it holds is the same.
    if (!want.empty()) {
      std::vector<IndexPair> part(want.size() - 1 + 4);
      const std::size_t cap = part.size() - 4;
      EXPECT_EQ(contact_pairs_avx2(hidden.data(), Y.data(), Z.data(), smass.data(), runs, i, X[se], Y[se], Z[se],
                                   r2, part.data(), 0, cap),
                cap + 1);
      for (std::size_t q = 0; q < cap; ++q) {
        ASSERT_EQ(part[q].a, want[q].a) << "trial " << trial;
        ASSERT_EQ(part[q].b, want[q].b) << "trial " << trial;
      }
      ++full;
    }
    pairs_seen += want.size();
    ++checked;
  }
  EXPECT_EQ(checked, 400);
  EXPECT_GT(full, 200);
  EXPECT_GT(pairs_seen, 1000u);
}

TEST(ContactKernel, OrderedPairIsMinThenMax) {
  for (Index a : {0u, 1u, 7u, 4000000000u}) {
    for (Index b : {0u, 2u, 7u, 4000000001u}) {
      const IndexPair p = ordered_pair(a, b);
      EXPECT_EQ(p.a, std::min(a, b));
      EXPECT_EQ(p.b, std::max(a, b));
    }
  }
}

}  // namespace
}  // namespace kudaku::core
