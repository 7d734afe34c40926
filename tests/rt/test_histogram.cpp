#include <gtest/gtest.h>

#include <thread>

#include "rt/histogram.hpp"

namespace kudaku::rt {
namespace {

TEST(Histogram, BucketsAreContiguousAndWithinThreePercent) {
  int prev = -1;
  for (std::int64_t v = 0; v < 200000; v += (v < 1000 ? 1 : 37)) {
    const int b = Histogram::bucket_of(v);
    EXPECT_GE(b, prev);
    EXPECT_LE(v, Histogram::bucket_upper(b));
    if (b > 0) {
      EXPECT_GT(v, Histogram::bucket_upper(b - 1));
    }
    EXPECT_LE(static_cast<double>(Histogram::bucket_upper(b) - v), 0.032 * static_cast<double>(v) + 1);
    prev = b;
  }
  EXPECT_EQ(Histogram::bucket_of(-5), 0);
  EXPECT_EQ(Histogram::bucket_of(std::int64_t{1} << 50), Histogram::kBuckets - 1);
}

TEST(Histogram, PercentilesOfAKnownSeries) {
  Histogram h;
  EXPECT_EQ(h.percentile(0.5), 0);
  for (int i = 1; i <= 1000; ++i) h.record(i * 1000);  // 1 us .. 1 ms
  EXPECT_EQ(h.count(), 1000u);
  EXPECT_EQ(h.max(), 1'000'000);
  EXPECT_NEAR(static_cast<double>(h.percentile(0.5)), 500'000, 0.032 * 500'000);
  EXPECT_NEAR(static_cast<double>(h.percentile(0.99)), 990'000, 0.032 * 990'000);
  EXPECT_EQ(h.percentile(1.0), 1'000'000);
  EXPECT_NEAR(h.mean(), 500'500, 1);
  h.reset();
  EXPECT_EQ(h.count(), 0u);
}

TEST(Histogram, ReadableWhileAnotherThreadRecords) {
  Histogram h;
  std::thread writer([&] {
    for (int i = 0; i < 200000; ++i) h.record(i % 5000);
  });
  while (h.count() < 200000) {
    EXPECT_LE(h.percentile(0.99), 5000);
  }
  writer.join();
  EXPECT_NEAR(static_cast<double>(h.percentile(0.99)), 4950, 0.032 * 4950);
  EXPECT_EQ(h.max(), 4999);
}

}  // namespace
}  // namespace kudaku::rt
