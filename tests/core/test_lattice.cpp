#include "core/lattice.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace kudaku::core {
namespace {

std::vector<int> spring_counts(const LatticeBody& b) {
  std::vector<int> c(b.positions_m.size(), 0);
  for (const auto& s : b.springs) {
    ++c[s.a];
    ++c[s.b];
  }
  return c;
}

TEST(Lattice, PaperSphereHas381MassesAnd1872Springs) {
  const LatticeBody b = build_lattice(Shape::sphere(0.04), 0.01);
  EXPECT_EQ(b.positions_m.size(), 381u);
  EXPECT_EQ(b.springs.size(), 1872u);
  const auto c = spring_counts(b);
  int interior = 0;
  for (int n : c) interior += n == 12;
  EXPECT_EQ(interior, 177);
}

TEST(Lattice, SmallSphereIsACentreAndItsTwelveNeighbours) {
  const LatticeBody b = build_lattice(Shape::sphere(0.011), 0.01);
  ASSERT_EQ(b.positions_m.size(), 13u);
  const auto c = spring_counts(b);
  int centre = -1;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (c[i] == 12) centre = static_cast<int>(i);
  }
  ASSERT_GE(centre, 0);
  EXPECT_LT(b.positions_m[centre].norm(), 1e-12);
}

TEST(Lattice, BoxByMassesHasExactlyTheProduct) {
  EXPECT_EQ(build_lattice(Shape::box_by_masses(10, 10, 10), 0.01).positions_m.size(), 1000u);
  EXPECT_EQ(build_lattice(Shape::box_by_masses(3, 4, 5), 0.01).positions_m.size(), 60u);
  EXPECT_EQ(build_lattice(Shape::box_by_masses(1, 1, 1), 0.02).positions_m.size(), 1u);
  EXPECT_EQ(build_lattice(Shape::box_by_masses(7, 2, 9), 0.005).positions_m.size(), 126u);
}

TEST(Lattice, EverySpringHasTheNaturalLengthAndNoCloserPairIsMissing) {
  const double L = 0.01;
  const LatticeBody b = build_lattice(Shape::box_by_masses(6, 5, 4), L);
  for (const auto& s : b.springs) {
    EXPECT_NEAR((b.positions_m[s.a] - b.positions_m[s.b]).norm(), L, 1e-12);
    EXPECT_LT(s.a, s.b);
  }
  // Every pair at distance L is a spring; no pair is closer than L.
  std::size_t pairs = 0;
  for (std::size_t i = 0; i < b.positions_m.size(); ++i) {
    for (std::size_t j = i + 1; j < b.positions_m.size(); ++j) {
      const double d = (b.positions_m[i] - b.positions_m[j]).norm();
      EXPECT_GT(d, L * (1 - 1e-9));
      if (d < L * (1 + 1e-9)) ++pairs;
    }
  }
  EXPECT_EQ(pairs, b.springs.size());
}

TEST(Lattice, InteriorMassOfALargeBodyHasTwelveSprings) {
  const LatticeBody b = build_lattice(Shape::sphere(0.03), 0.01);
  const auto c = spring_counts(b);
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_LE(c[i], 12);
    if (b.positions_m[i].norm() < 1e-12) {
      EXPECT_EQ(c[i], 12);
    }
  }
}

TEST(Lattice, OriginIsAMassAndTheBodyIsCentredOnIt) {
  const LatticeBody b = build_lattice(Shape::sphere(0.04), 0.01);
  Vec3 sum = Vec3::Zero();
  bool has_origin = false;
  for (const Vec3& p : b.positions_m) {
    sum += p;
    has_origin |= p.norm() < 1e-12;
  }
  EXPECT_TRUE(has_origin);
  EXPECT_LT((sum / b.positions_m.size()).norm(), 1e-12);
}

TEST(Lattice, CylinderCapsuleAndCsg) {
  const double L = 0.01;
  const auto cyl = build_lattice(Shape::cylinder(0.02, 0.04), L);
  for (const Vec3& p : cyl.positions_m) {
    EXPECT_LE(std::abs(p.z()), 0.02 + 1e-9);
    EXPECT_LE(p.head<2>().norm(), 0.02 + 1e-9);
  }
  const auto cap = build_lattice(Shape::capsule(0.015, 0.04), L);
  const auto cyl_in_cap = build_lattice(Shape::cylinder(0.015, 0.04), L);
  EXPECT_GT(cap.positions_m.size(), cyl_in_cap.positions_m.size());

  // A union of two disjoint spheres has the sum of their masses; a difference removes a core.
  Shape a = Shape::sphere(0.02);
  a.offset_m = Vec3(-0.05, 0, 0);
  Shape b2 = Shape::sphere(0.02);
  b2.offset_m = Vec3(0.05, 0, 0);
  const auto uni = build_lattice(Shape::unite({a, b2}), L);
  const auto one = build_lattice(Shape::sphere(0.02), L);
  EXPECT_EQ(uni.positions_m.size(), 2 * one.positions_m.size());
  const auto shell = build_lattice(Shape::subtract({Shape::sphere(0.04), Shape::sphere(0.02)}), L);
  EXPECT_EQ(shell.positions_m.size(), 381u - one.positions_m.size());
  for (const Vec3& p : shell.positions_m) EXPECT_GT(p.norm(), 0.02);
}

}  // namespace
}  // namespace kudaku::core
