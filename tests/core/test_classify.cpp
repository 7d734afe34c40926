#include "core/classify.hpp"

#include <gtest/gtest.h>

#include "core/scene.hpp"

namespace kudaku::core {
namespace {

TEST(Classify, EachClassFromItsMeasuredState) {
  const ClassifierDesc c;  // documented defaults
  EXPECT_EQ(classify_outcome(c, 0.0, 0.0, 1.0), Outcome::kStability);
  EXPECT_EQ(classify_outcome(c, 0.10, 0.0, 1.0), Outcome::kCrack);
  EXPECT_EQ(classify_outcome(c, 0.10, 0.01, 0.99), Outcome::kCrack);
  EXPECT_EQ(classify_outcome(c, 0.80, 0.02, 1.0), Outcome::kCrush);
  EXPECT_EQ(classify_outcome(c, 0.70, 0.30, 0.80), Outcome::kDisunion);
  // Many broken springs with the shape held together is a crack, not a crush.
  EXPECT_EQ(classify_outcome(c, 0.80, 0.20, 1.0), Outcome::kCrack);
  // A few yielded springs and no break is still stability.
  EXPECT_EQ(classify_outcome(c, 0.005, 0.0, 1.0), Outcome::kStability);
  EXPECT_EQ(classify_outcome(c, 0.80, 0.55, 0.20), Outcome::kSmash);
}

TEST(Classify, ThresholdsComeFromTheConfig) {
  ClassifierDesc c;
  c.smash_max_largest_share = 0.9;
  EXPECT_EQ(classify_outcome(c, 0.70, 0.30, 0.80), Outcome::kSmash);
  c = ClassifierDesc{};
  c.crush_min_yielded = 0.95;
  EXPECT_EQ(classify_outcome(c, 0.80, 0.02, 1.0), Outcome::kCrack);
  c.crush_min_yielded = 0.5;
  c.crush_max_broken = 0.01;
  EXPECT_EQ(classify_outcome(c, 0.80, 0.02, 1.0), Outcome::kCrack);
  c.stability_max_yielded = 0.2;
  EXPECT_EQ(classify_outcome(c, 0.10, 0.0, 1.0), Outcome::kStability);
  EXPECT_EQ(classify_outcome(c, 0.10, 0.001, 1.0), Outcome::kCrack);
}

TEST(Classify, Names) {
  EXPECT_EQ(outcome_name(Outcome::kSmash), "smash");
  EXPECT_EQ(outcome_name(Outcome::kDisunion), "disunion");
  EXPECT_EQ(outcome_name(Outcome::kCrush), "crush");
  EXPECT_EQ(outcome_name(Outcome::kCrack), "crack");
  EXPECT_EQ(outcome_name(Outcome::kStability), "stability");
}

}  // namespace
}  // namespace kudaku::core
