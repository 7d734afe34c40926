#include <gtest/gtest.h>

#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "rt/sched.hpp"

namespace kudaku::rt {
namespace {

TEST(Sched, ZeroPriorityAndNoCpuAreNoOps) {
  EXPECT_EQ(set_fifo_priority(0), "");
  EXPECT_EQ(set_cpu_affinity(-1), "");
}

TEST(Sched, OutOfRangePriorityIsExplained) {
  const std::string msg = set_fifo_priority(1000);
  EXPECT_NE(msg.find("out of range"), std::string::npos) << msg;
}

TEST(Sched, FifoPriorityIsAppliedOrTheFailureExplained) {
  // In a thread of its own, so the test runner's thread keeps its policy.
  std::thread t([] {
    const std::string msg = set_fifo_priority(10);
    int policy = 0;
    sched_param sp{};
    pthread_getschedparam(pthread_self(), &policy, &sp);
    if (msg.empty()) {
      EXPECT_EQ(policy, SCHED_FIFO);
      EXPECT_EQ(sp.sched_priority, 10);
    } else {
      EXPECT_NE(msg.find("SCHED_FIFO"), std::string::npos) << msg;
      EXPECT_EQ(policy, SCHED_OTHER);
    }
  });
  t.join();
}

TEST(Sched, AffinityPinsToOneCpu) {
  std::thread t([] {
    ASSERT_EQ(set_cpu_affinity(0), "");
    cpu_set_t set;
    CPU_ZERO(&set);
    pthread_getaffinity_np(pthread_self(), sizeof set, &set);
    EXPECT_EQ(CPU_COUNT(&set), 1);
    EXPECT_TRUE(CPU_ISSET(0, &set));
  });
  t.join();
}

// The output thread follows the tick: its CPU, and under SCHED_FIFO one level below it
// (is_real_time tells which).
TEST(Sched, AThreadFollowsTheCallersCpuAndPriorityBelowIt) {
  std::thread t([] {
    ASSERT_EQ(set_cpu_affinity(0), "");
    const bool fifo = set_fifo_priority(10).empty();  // needs root or CAP_SYS_NICE
    std::atomic<bool> go{false};
    std::thread other([&] {
      while (!go.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    });
    EXPECT_EQ(follow_calling_thread(other.native_handle(), 1), "");
    cpu_set_t set;
    CPU_ZERO(&set);
    pthread_getaffinity_np(other.native_handle(), sizeof set, &set);
    EXPECT_EQ(CPU_COUNT(&set), 1);
    EXPECT_TRUE(CPU_ISSET(0, &set));
    int policy = 0;
    sched_param sp{};
    pthread_getschedparam(other.native_handle(), &policy, &sp);
    if (fifo) {
      EXPECT_EQ(policy, SCHED_FIFO);
      EXPECT_EQ(sp.sched_priority, 9);
    } else {
      EXPECT_EQ(policy, SCHED_OTHER);
    }
    EXPECT_EQ(is_real_time(other.native_handle()), fifo);
    EXPECT_EQ(is_real_time(pthread_self()), fifo);
    go.store(true);
    other.join();
  });
  t.join();
}

TEST(Sched, LockMemorySucceedsOrExplains) {
  const std::string msg = lock_memory();
  if (!msg.empty()) {
    EXPECT_NE(msg.find("mlockall"), std::string::npos) << msg;
  }
  prefault_stack();
  set_thread_name("kudaku-test-thread-long-name");
}

}  // namespace
}  // namespace kudaku::rt
