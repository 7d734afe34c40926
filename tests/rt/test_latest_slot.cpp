// rt::LatestSlot (the tick's hand-off of its outputs) and rt::Doorbell (the wake-up beside it).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>

#include "rt/doorbell.hpp"
#include "rt/latest_slot.hpp"

namespace kudaku::rt {
namespace {

struct Pair {
  std::uint64_t a = 0;
  std::uint64_t b = 0;  // always a's copy: a torn read would show them apart
};

TEST(LatestSlot, TakesTheNewestValueOnceAndReportsReplacedOnes) {
  LatestSlot<Pair> slot;
  EXPECT_EQ(slot.take(), nullptr);
  EXPECT_FALSE(slot.pending());
  slot.back() = {1, 1};
  EXPECT_FALSE(slot.publish());
  EXPECT_TRUE(slot.pending());
  Pair* p = slot.take();
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->a, 1u);
  EXPECT_EQ(slot.take(), nullptr);  // once
  slot.back() = {2, 2};
  EXPECT_FALSE(slot.publish());
  slot.back() = {3, 3};
  EXPECT_TRUE(slot.publish());  // 2 was never taken: replaced
  p = slot.take();
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->a, 3u);
  EXPECT_EQ(slot.take(), nullptr);
}

TEST(LatestSlot, TheConsumerSeesIncreasingUntornValuesWhileTheProducerNeverWaits) {
  LatestSlot<Pair> slot;
  Doorbell bell;
  constexpr std::uint64_t kValues = 200000;
  std::atomic<bool> done{false};
  std::uint64_t seen = 0, last = 0, torn = 0, backwards = 0;
  std::thread consumer([&] {
    for (;;) {
      const std::uint32_t t = bell.ticket();
      if (Pair* p = slot.take()) {
        if (p->a != p->b) ++torn;
        if (p->a <= last) ++backwards;
        last = p->a;
        ++seen;
        continue;
      }
      if (done.load()) return;
      bell.wait(t, 10'000'000);
    }
  });
  std::uint64_t replaced = 0;
  for (std::uint64_t v = 1; v <= kValues; ++v) {
    Pair& b = slot.back();
    b.a = v;
    b.b = v;
    if (slot.publish()) ++replaced;
    bell.ring();
  }
  done.store(true);
  bell.ring();
  consumer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  EXPECT_EQ(last, kValues);  // the last value is never lost
  EXPECT_EQ(seen + replaced, kValues);  // every value was taken or reported replaced
}

TEST(Doorbell, ARingWakesTheWaiterAndARingBeforeTheWaitIsNotLost) {
  Doorbell bell;
  // Rung between ticket() and wait(): the wait returns at once (a 10 s timeout would fail it).
  const std::uint32_t t = bell.ticket();
  bell.ring();
  const auto t0 = std::chrono::steady_clock::now();
  bell.wait(t, 10'000'000'000);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  // A sleeping waiter is woken.
  std::atomic<bool> woke{false};
  const std::uint32_t t2 = bell.ticket();
  std::thread waiter([&] {
    bell.wait(t2, 10'000'000'000);
    woke.store(true);
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const auto t1 = std::chrono::steady_clock::now();
  bell.ring();
  waiter.join();
  EXPECT_TRUE(woke.load());
  EXPECT_LT(std::chrono::steady_clock::now() - t1, std::chrono::seconds(5));
}

}  // namespace
}  // namespace kudaku::rt
