// The outcome classes of docs/model.md, "Outcome classes": each criterion on a measured state.
#include "core/classify.hpp"

#include <gtest/gtest.h>

#include "core/scene.hpp"

namespace kudaku::core {
namespace {

// yielded, broken, largest piece, shape change
OutcomeMeasures m(double y, double b, double s, double d) { return {y, b, s, d}; }

TEST(Classify, EachClassFromItsMeasuredState) {
  const ClassifierDesc c;  // documented defaults
  // Smash: no piece holds half of the masses.
  EXPECT_EQ(classify_outcome(c, m(0.95, 0.80, 0.10, 0.3)), Outcome::kSmash);
  // Disunion: a large piece and small ones holding at least a twentieth.
  EXPECT_EQ(classify_outcome(c, m(0.80, 0.40, 0.80, 0.5)), Outcome::kDisunion);
  // Crush: one piece whose shape collapsed, here with no break at all.
  EXPECT_EQ(classify_outcome(c, m(0.95, 0.0, 1.0, 0.18)), Outcome::kCrush);
  // Crack: broken springs, the shape kept (a few debris masses knocked out are allowed).
  EXPECT_EQ(classify_outcome(c, m(0.20, 0.04, 0.99, 0.02)), Outcome::kCrack);
  // Dent: yielded springs only, the shape kept: neither a crack nor stability.
  EXPECT_EQ(classify_outcome(c, m(0.08, 0.0, 1.0, 0.01)), Outcome::kDent);
  EXPECT_EQ(classify_outcome(c, m(0.0005, 0.0, 1.0, 0.0)), Outcome::kDent);
  // Stability: no spring left the elastic range.
  EXPECT_EQ(classify_outcome(c, m(0.0, 0.0, 1.0, 0.004)), Outcome::kStability);
}

TEST(Classify, BoundariesAreTheDocumentedOnes) {
  const ClassifierDesc c;
  EXPECT_EQ(classify_outcome(c, m(0.9, 0.5, 0.4999, 0.0)), Outcome::kSmash);
  EXPECT_EQ(classify_outcome(c, m(0.9, 0.5, 0.5, 0.0)), Outcome::kDisunion);
  EXPECT_EQ(classify_outcome(c, m(0.3, 0.1, 0.9499, 0.0)), Outcome::kDisunion);
  EXPECT_EQ(classify_outcome(c, m(0.3, 0.1, 0.95, 0.0)), Outcome::kCrack);
  EXPECT_EQ(classify_outcome(c, m(0.3, 0.1, 1.0, 0.0999)), Outcome::kCrack);
  EXPECT_EQ(classify_outcome(c, m(0.3, 0.1, 1.0, 0.1)), Outcome::kCrush);
}

TEST(Classify, ThresholdsComeFromTheConfig) {
  ClassifierDesc c;
  c.smash_max_largest_share = 0.9;
  EXPECT_EQ(classify_outcome(c, m(0.70, 0.30, 0.80, 0.0)), Outcome::kSmash);
  c = ClassifierDesc{};
  c.crush_min_shape_change = 0.3;
  EXPECT_EQ(classify_outcome(c, m(0.95, 0.0, 1.0, 0.18)), Outcome::kDent);
  c.stability_max_yielded = 0.1;
  EXPECT_EQ(classify_outcome(c, m(0.08, 0.0, 1.0, 0.01)), Outcome::kStability);
  EXPECT_EQ(classify_outcome(c, m(0.08, 0.001, 1.0, 0.01)), Outcome::kCrack);
}

TEST(Classify, Names) {
  EXPECT_EQ(outcome_name(Outcome::kSmash), "smash");
  EXPECT_EQ(outcome_name(Outcome::kDisunion), "disunion");
  EXPECT_EQ(outcome_name(Outcome::kCrush), "crush");
  EXPECT_EQ(outcome_name(Outcome::kCrack), "crack");
  EXPECT_EQ(outcome_name(Outcome::kDent), "dent");
  EXPECT_EQ(outcome_name(Outcome::kStability), "stability");
}

// The enum's values are the DDS contract's OUTCOME_* constants (idl/kudaku.idl).
TEST(Classify, ValuesMatchTheWireConstants) {
  EXPECT_EQ(static_cast<int>(Outcome::kStability), 0);
  EXPECT_EQ(static_cast<int>(Outcome::kCrack), 1);
  EXPECT_EQ(static_cast<int>(Outcome::kCrush), 2);
  EXPECT_EQ(static_cast<int>(Outcome::kDisunion), 3);
  EXPECT_EQ(static_cast<int>(Outcome::kSmash), 4);
  EXPECT_EQ(static_cast<int>(Outcome::kDent), 5);
}

}  // namespace
}  // namespace kudaku::core
