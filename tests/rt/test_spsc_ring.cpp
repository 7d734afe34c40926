// rt::SpscRing (the tick's queue of its outputs) and rt::Doorbell (the wake-up beside it).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <thread>
#include <vector>

#include "rt/doorbell.hpp"
#include "rt/spsc_ring.hpp"

namespace kudaku::rt {
namespace {

struct Pair {
  std::uint64_t a = 0;
  std::uint64_t b = 0;  // always a's copy: a torn read would show them apart
};

TEST(SpscRing, HandsValuesOverInTheOrderTheyWerePublished) {
  SpscRing<Pair, 4> ring;
  EXPECT_EQ(ring.front(), nullptr);
  for (std::uint64_t v = 1; v <= 3; ++v) {
    ring.back() = {v, v};
    EXPECT_FALSE(ring.publish());
  }
  EXPECT_EQ(ring.size(), 3u);
  for (std::uint64_t v = 1; v <= 2; ++v) {
    Pair* p = ring.front();
    ASSERT_NE(p, nullptr);
    EXPECT_EQ(p->a, v);
    EXPECT_EQ(ring.front(), p);  // the same until pop()
    ring.pop();
  }
  // Wraps around the slots: 3 is still first.
  for (std::uint64_t v = 4; v <= 6; ++v) {
    ring.back() = {v, v};
    EXPECT_FALSE(ring.publish());
  }
  for (std::uint64_t v = 3; v <= 6; ++v) {
    Pair* p = ring.front();
    ASSERT_NE(p, nullptr);
    EXPECT_EQ(p->a, v);
    ring.pop();
  }
  EXPECT_EQ(ring.front(), nullptr);
  EXPECT_EQ(ring.size(), 0u);
}

TEST(SpscRing, AFullRingDropsTheNewestValueAndSaysSo) {
  SpscRing<Pair, 4> ring;
  for (std::uint64_t v = 1; v <= 4; ++v) {
    ring.back() = {v, v};
    EXPECT_FALSE(ring.publish());
  }
  ring.back() = {5, 5};
  EXPECT_TRUE(ring.publish());  // full: 5 is dropped, the queued ones stay
  ring.back() = {6, 6};
  EXPECT_TRUE(ring.publish());
  EXPECT_EQ(ring.size(), 4u);
  ring.pop();  // 1 read: room for one more
  ring.back() = {7, 7};
  EXPECT_FALSE(ring.publish());
  for (std::uint64_t v : {2u, 3u, 4u, 7u}) {
    Pair* p = ring.front();
    ASSERT_NE(p, nullptr);
    EXPECT_EQ(p->a, v);
    ring.pop();
  }
  EXPECT_EQ(ring.front(), nullptr);
}

TEST(SpscRing, BackStaysTheSameBufferUntilPublishEvenWhenTheConsumerFreesASlot) {
  SpscRing<Pair, 2> ring;
  ring.back() = {1, 1};
  ring.publish();
  // A free slot: back() latches it on the first call and keeps it.
  Pair* first = &ring.back();
  first->a = 2;
  EXPECT_EQ(&ring.back(), first);
  first->b = 2;
  EXPECT_FALSE(ring.publish());
  // Full: back() is the spare, and stays it although the consumer frees a slot meanwhile.
  Pair* spare = &ring.back();
  spare->a = 3;
  ASSERT_NE(ring.front(), nullptr);
  EXPECT_NE(ring.front(), spare);
  ring.pop();
  EXPECT_EQ(&ring.back(), spare);
  spare->b = 3;
  EXPECT_TRUE(ring.publish());  // dropped: it was the spare
  // The next tick gets the freed slot.
  Pair* next = &ring.back();
  EXPECT_NE(next, spare);
  *next = {4, 4};
  EXPECT_FALSE(ring.publish());
  for (std::uint64_t v : {2u, 4u}) {
    Pair* p = ring.front();
    ASSERT_NE(p, nullptr);
    EXPECT_EQ(p->a, v);
    EXPECT_EQ(p->b, v);
    ring.pop();
  }
  EXPECT_EQ(ring.front(), nullptr);
}

TEST(SpscRing, TheConsumerSeesIncreasingUntornValuesAndNoneIsLostWhileTheRingHasRoom) {
  SpscRing<Pair, 32> ring;
  Doorbell bell;
  constexpr std::uint64_t kValues = 200000;
  std::atomic<bool> done{false};
  std::uint64_t seen = 0, last = 0, torn = 0, backwards = 0, gaps = 0;
  // dropped_before[v]: values the producer dropped before it queued v (so a gap the consumer sees
  // between two values must be exactly those drops).
  std::vector<std::uint32_t> dropped_before(kValues + 1, 0);
  std::thread consumer([&] {
    std::uint64_t prev_dropped = 0;
    for (;;) {
      const std::uint32_t t = bell.ticket();
      if (Pair* p = ring.front()) {
        const Pair v = *p;
        ring.pop();
        if (v.a != v.b) ++torn;
        if (v.a <= last) ++backwards;
        // Values skipped since the previous one must all have been dropped by the producer.
        const std::uint64_t dropped = dropped_before[v.a];
        if (v.a - last - 1 != dropped - prev_dropped) ++gaps;
        prev_dropped = dropped;
        last = v.a;
        ++seen;
        continue;
      }
      if (done.load()) return;
      bell.wait(t, 10'000'000);
    }
  });
  std::uint64_t dropped = 0;
  for (std::uint64_t v = 1; v <= kValues; ++v) {
    Pair& b = ring.back();
    b.a = v;
    dropped_before[v] = static_cast<std::uint32_t>(dropped);  // published with v (release store)
    b.b = v;
    if (ring.publish()) ++dropped;
    if ((v & 7) == 0) {
      bell.ring();
      std::this_thread::yield();  // lets the consumer in now and then: both a full and a non-full ring
    }
  }
  done.store(true);
  bell.ring();
  consumer.join();
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(backwards, 0u);
  EXPECT_EQ(gaps, 0u);  // nothing lost but the values dropped for a full ring
  EXPECT_EQ(seen + dropped, kValues);  // every value was seen or reported dropped
  std::printf("SpscRing stress: %llu values, %llu seen, %llu dropped\n",
              static_cast<unsigned long long>(kValues), static_cast<unsigned long long>(seen),
              static_cast<unsigned long long>(dropped));
}

TEST(SpscRing, AConsumerStalledForUpToNPushesLosesNothing) {
  constexpr std::size_t kN = 32;
  constexpr std::uint64_t kRounds = 500;
  SpscRing<Pair, kN> ring;
  // Each round the consumer stalls while the producer pushes 1 to N values (the round's number
  // of them), then reads them all: none may be dropped, missing or out of order.
  std::atomic<std::uint64_t> pushed_rounds{0}, drained_rounds{0};
  std::uint64_t dropped = 0;
  std::thread producer([&] {
    std::uint64_t v = 0;
    for (std::uint64_t r = 1; r <= kRounds; ++r) {
      while (drained_rounds.load(std::memory_order_acquire) < r - 1) std::this_thread::yield();
      const std::uint64_t k = 1 + (r - 1) % kN;
      for (std::uint64_t i = 0; i < k; ++i) {
        ++v;
        ring.back() = {v, v};
        if (ring.publish()) ++dropped;
      }
      pushed_rounds.store(r, std::memory_order_release);
    }
  });
  std::uint64_t expect = 1, wrong = 0, short_rounds = 0;
  for (std::uint64_t r = 1; r <= kRounds; ++r) {
    while (pushed_rounds.load(std::memory_order_acquire) < r) std::this_thread::yield();
    const std::uint64_t k = 1 + (r - 1) % kN;
    std::uint64_t got = 0;
    while (Pair* p = ring.front()) {
      if (p->a != expect || p->b != expect) ++wrong;
      ++expect;
      ++got;
      ring.pop();
    }
    if (got != k) ++short_rounds;
    drained_rounds.store(r, std::memory_order_release);
  }
  producer.join();
  EXPECT_EQ(dropped, 0u);
  EXPECT_EQ(wrong, 0u);
  EXPECT_EQ(short_rounds, 0u);
  // One more than N while stalled: the newest one is dropped, the N before it are kept.
  for (std::uint64_t i = 0; i < kN; ++i) {
    ring.back() = {i, i};
    EXPECT_FALSE(ring.publish());
  }
  ring.back() = {kN, kN};
  EXPECT_TRUE(ring.publish());
  EXPECT_EQ(ring.size(), kN);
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
