#include <gtest/gtest.h>

#include <cstring>
#include <thread>

#include "rt/log_queue.hpp"
#include "rt/spsc_queue.hpp"

namespace kudaku::rt {
namespace {

TEST(SpscQueue, FifoAndDropsWhenFull) {
  SpscQueue<int, 4> q;
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(q.try_push(i));
  EXPECT_FALSE(q.try_push(99));
  EXPECT_EQ(q.dropped(), 1u);
  int v = -1;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(q.try_pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(q.try_pop(v));
}

TEST(SpscQueue, TwoThreadsKeepOrderAndLoseNothing) {
  SpscQueue<std::uint64_t, 64> q;
  constexpr std::uint64_t kN = 200000;
  std::thread producer([&] {
    // Retry when full: nothing is lost, and the drop counter shows how often it was full.
    for (std::uint64_t i = 1; i <= kN; ++i)
      while (!q.try_push(i)) std::this_thread::yield();
  });
  std::uint64_t expected = 1, v = 0;
  while (expected <= kN) {
    if (q.try_pop(v)) {
      ASSERT_EQ(v, expected);
      ++expected;
    } else {
      std::this_thread::yield();
    }
  }
  producer.join();
  EXPECT_FALSE(q.try_pop(v));
}

TEST(LogQueue, FormatsIntoAFixedRecordAndTruncates) {
  LogQueue q;
  EXPECT_TRUE(q.push(5, LogLevel::kWarn, "tick %d late by %.1f us", 42, 12.5));
  std::string long_text(1000, 'x');
  EXPECT_TRUE(q.push(6, LogLevel::kInfo, "%s", long_text.c_str()));
  LogRecord r;
  ASSERT_TRUE(q.pop(r));
  EXPECT_EQ(r.level, LogLevel::kWarn);
  EXPECT_EQ(r.time_ns, 5);
  EXPECT_STREQ(r.text, "tick 42 late by 12.5 us");
  ASSERT_TRUE(q.pop(r));
  EXPECT_EQ(std::strlen(r.text), sizeof r.text - 1);
}

}  // namespace
}  // namespace kudaku::rt
