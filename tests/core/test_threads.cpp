// Multi-threaded stepping (core/world.hpp, WorldOptions): one thread and two threads give
// bit-identical states at every step, and a step on two threads does not allocate.
#include <gtest/gtest.h>
#include <pthread.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <new>
#include <thread>
#include <vector>

#include "core/worker_pool.hpp"
#include "core/world.hpp"
#include "friction_scene.hpp"

#include "count_new.hpp"  // step() must not allocate: g_allocations, g_counting

using kudaku::test::g_allocations;
using kudaku::test::g_counting;

namespace kudaku::core {
namespace {

BodyDesc sphere(const std::string& name, double r, double yp, double bp, const Vec3& pos, const Vec3& vel) {
  BodyDesc b;
  b.name = name;
  b.material.yield_ratio = yp;
  b.material.break_ratio = bp;
  b.shape = Shape::sphere(r);
  b.position_m = pos;
  b.velocity_m_per_s = vel;
  return b;
}

// The drop test: 381 masses onto the floor at 0.6 m/s, weak enough to break.
SceneDesc drop_scene() {
  SceneDesc s;
  s.bodies.push_back(sphere("ball", 0.04, 1.01, 1.05, Vec3(0, 0, 0.045), Vec3(0, 0, -0.6)));
  return s;
}

// Pattern (d) of the paper, as config/scenes/pattern_d.yaml: a driven sphere onto a harder one.
SceneDesc pattern_d_scene() {
  SceneDesc s;
  BodyDesc d1 = sphere("D1", 0.04, 1.02, 1.05, Vec3(0.01, 0, 0.1030), Vec3(0, 0, -0.3));
  d1.drive_handle_fraction = 0.5;
  d1.drive_velocity_m_per_s = Vec3(0, 0, -0.3);
  d1.drive_duration_s = 0.15;
  BodyDesc d2 = sphere("D2", 0.04, 1.02, 1.05, Vec3(0, 0, 0.0326599), Vec3::Zero());
  d2.material.k1_n_per_m = 100.0;
  d2.material.k2_n_per_m = 1.0;
  s.bodies.push_back(d1);
  s.bodies.push_back(d2);
  return s;
}

// A box of 18 x 18 x 18 = 5832 masses falling onto the floor, struck by a sphere: floor and
// mass-mass contact, yielding and breaking.
SceneDesc large_box_scene() {
  SceneDesc s;
  BodyDesc box;
  box.name = "box";
  box.material.yield_ratio = 1.01;
  box.material.break_ratio = 1.03;
  box.shape = Shape::box_by_masses(18, 18, 18);
  box.position_m = Vec3(-0.085, -0.075, 0.012);
  box.velocity_m_per_s = Vec3(0, 0, -0.8);
  s.bodies.push_back(box);
  s.bodies.push_back(sphere("striker", 0.03, 1.02, 1.06, Vec3(0.0013, 0.0021, 0.205), Vec3(0, 0, -2.0)));
  return s;
}

// A haptic tool pressed into a box: tool contact springs and the coupling on the calling thread.
SceneDesc tool_scene() {
  SceneDesc s;
  BodyDesc box;
  box.name = "box";
  box.material.yield_ratio = 1.02;
  box.material.break_ratio = 1.05;
  box.shape = Shape::box_by_masses(10, 10, 6);
  box.position_m = Vec3(-0.045, -0.04, 0.0081650);
  s.bodies.push_back(box);
  BodyDesc tool;
  tool.name = "tool";
  tool.material.yield_ratio = 1.5;
  tool.material.break_ratio = 2.0;
  tool.material.k1_n_per_m = 200.0;
  tool.shape = Shape::capsule(0.01, 0.04);
  tool.position_m = Vec3(0.0021, -0.0013, 0.09);
  tool.tool.enabled = true;
  s.bodies.push_back(tool);
  return s;
}

WorldOptions threads(int t) {
  WorldOptions o;
  o.threads = t;
  o.parallel_min_masses = 0;  // split every scene, however small
  return o;
}

struct RunCounts {
  Index broken = 0, yielded = 0, contacts = 0, floor = 0;
};

// Steps the scene on one and on two threads side by side; the states must match bit for bit after
// every step (and so their state hashes).
RunCounts expect_identical(const SceneDesc& scene, int steps, bool move_tool = false) {
  World w1(scene, threads(1));
  World w2(scene, threads(2));
  EXPECT_EQ(w1.step_threads(), 1);
  EXPECT_EQ(w2.step_threads(), 2);
  RunCounts n;
  for (int k = 0; k < steps; ++k) {
    if (move_tool) {
      const Vec3 p = scene.bodies[1].position_m - Vec3(0, 0, 0.1 * 1e-3 * (k + 1));  // 0.1 m/s down
      w1.set_tool_target(0, p, Quat::Identity());
      w2.set_tool_target(0, p, Quat::Identity());
    }
    w1.step();
    w2.step();
    EXPECT_TRUE(w1.state() == w2.state())
        << scene.bodies[0].name << " step " << k << ": " << first_difference(w1.state(), w2.state());
    if (!(w1.state() == w2.state())) break;
    EXPECT_EQ(w1.profile().cg_iterations, w2.profile().cg_iterations);
    EXPECT_EQ(w1.profile().contacts, w2.profile().contacts);
    n.broken += w1.profile().springs_broken;
    n.yielded += w1.profile().springs_yielded;
    n.contacts += w1.profile().contacts;
    n.floor += w1.profile().floor_contacts;
  }
  for (Index t = 0; t < w1.model().tools.size(); ++t) {
    EXPECT_EQ(std::memcmp(w1.tool_wrench(t).force_n.data(), w2.tool_wrench(t).force_n.data(), sizeof(Vec3)), 0);
  }
  const auto f1 = w1.fragment_of_mass(), f2 = w2.fragment_of_mass();
  EXPECT_TRUE(std::equal(f1.begin(), f1.end(), f2.begin(), f2.end()));
  return n;
}

TEST(Threads, DropIsBitIdenticalOnOneAndTwoThreads) {
  const RunCounts n = expect_identical(drop_scene(), 300);
  EXPECT_GT(n.floor, 0u);
  EXPECT_GT(n.broken, 0u);
}

TEST(Threads, PatternDIsBitIdenticalOnOneAndTwoThreads) {
  const RunCounts n = expect_identical(pattern_d_scene(), 300);  // past the drive's release (150)
  EXPECT_GT(n.contacts, 0u);
  EXPECT_GT(n.broken, 0u);
}

TEST(Threads, LargeBoxIsBitIdenticalOnOneAndTwoThreads) {
  const SceneDesc s = large_box_scene();
  ASSERT_GE(World(s).model().mass_count(), 5000u);
  const RunCounts n = expect_identical(s, 200);
  EXPECT_GT(n.floor, 0u);
  EXPECT_GT(n.contacts, 0u);
  EXPECT_GT(n.yielded, 0u);
  EXPECT_GT(n.broken, 0u);
}

TEST(Threads, ToolIsBitIdenticalOnOneAndTwoThreads) {
  expect_identical(tool_scene(), 300, true);
}

TEST(Threads, ThreeThreadsMatchToo) {
  World w1(pattern_d_scene(), threads(1));
  World w3(pattern_d_scene(), threads(3));
  for (int k = 0; k < 200; ++k) {
    w1.step();
    w3.step();
  }
  EXPECT_TRUE(w1.state() == w3.state());
}

TEST(Threads, BelowTheThresholdTheCallerStepsAlone) {
  WorldOptions o;
  o.threads = 2;
  o.parallel_min_masses = 1000;
  EXPECT_EQ(World(drop_scene(), o).step_threads(), 1);        // 381 masses
  EXPECT_EQ(World(large_box_scene(), o).step_threads(), 2);   // 5832 + 93
  EXPECT_EQ(World(large_box_scene(), o).threads(), 2);
}

TEST(Threads, WorkerStartHookRunsOnceOnEachWorker) {
  std::atomic<int> calls{0};
  std::atomic<bool> on_caller{false};
  const auto caller = std::this_thread::get_id();
  WorldOptions o = threads(3);
  o.on_worker_start = [&] {
    calls.fetch_add(1);
    if (std::this_thread::get_id() == caller) on_caller = true;
  };
  {
    World w(drop_scene(), o);
    EXPECT_EQ(calls.load(), 2);  // set before the constructor returns
    for (int k = 0; k < 10; ++k) w.step();
  }
  EXPECT_EQ(calls.load(), 2);
  EXPECT_FALSE(on_caller.load());
}

TEST(Threads, AMovedWorldKeepsStepping) {
  World a(pattern_d_scene(), threads(2));
  World ref(pattern_d_scene(), threads(1));
  for (int k = 0; k < 50; ++k) {
    a.step();
    ref.step();
  }
  World b(std::move(a));
  for (int k = 0; k < 50; ++k) {
    b.step();
    ref.step();
  }
  EXPECT_TRUE(b.state() == ref.state());
}

TEST(Threads, StepOnTwoThreadsDoesNotAllocate) {
  SceneDesc s;
  s.bodies.push_back(sphere("a", 0.04, 1.01, 1.02, Vec3(0, 0, 0.05), Vec3(0, 0, -0.6)));
  s.bodies.push_back(sphere("b", 0.04, 1.01, 1.05, Vec3(0.2, 0, 0.05), Vec3(-0.5, 0, -0.3)));
  World w(s, threads(2));
  ASSERT_EQ(w.step_threads(), 2);
  w.step();  // the workers are running
  g_allocations = 0;
  g_counting = true;
  Index broken = 0, spread = 0;
  for (int k = 0; k < 300; ++k) {
    w.step();
    broken += w.profile().springs_broken;
    spread += w.profile().contact_list_spread;
  }
  g_counting = false;
  ASSERT_GT(broken, 0u);
  ASSERT_GT(spread, 0u);  // contact lists built over substeps, searched on both threads
  EXPECT_EQ(g_allocations.load(), 0);
}

// ---- The pool's threads on the ways out (no thread left joinable, nothing leaves a thread) ----

int threads_of_this_process() {
  int n = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator("/proc/self/task")) ++n;
  return n;
}

TEST(WorkerPoolFailures, AStartHookThatThrowsIsReportedByNameAndEveryWorkerIsJoined) {
  const int before = threads_of_this_process();
  std::atomic<int> calls{0};
  const std::function<void()> hook = [&] {
    if (calls.fetch_add(1) == 1) throw std::runtime_error("no real-time priority");
  };
  try {
    WorkerPool pool(4, hook);
    ADD_FAILURE() << "the constructor returned";
  } catch (const std::runtime_error& e) {
    EXPECT_TRUE(std::string(e.what()).find("of 4: its start hook failed: no real-time priority") !=
                std::string::npos)
        << e.what();
    EXPECT_EQ(std::string(e.what()).rfind("worker thread ", 0), 0u) << e.what();
  }
  EXPECT_EQ(calls.load(), 3);  // every worker ran its hook, then was stopped and joined
  EXPECT_EQ(threads_of_this_process(), before);
  // Through World: the scene's constructor throws the same, and no step thread is left.
  WorldOptions o = threads(3);
  o.on_worker_start = [] { throw std::runtime_error("affinity refused"); };
  EXPECT_THROW(World(drop_scene(), o), std::runtime_error);
  EXPECT_EQ(threads_of_this_process(), before);
}

TEST(WorkerPoolFailures, ATaskThatThrowsOnAWorkerIsRethrownByRunAndThePoolGoesOn) {
  WorkerPool pool(3, {});
  std::atomic<int> ran{0};
  struct Ctx {
    std::atomic<int>* ran;
    int throw_on;
  };
  auto task = [](void* c, int t) {
    auto* ctx = static_cast<Ctx*>(c);
    ctx->ran->fetch_add(1);
    if (t == ctx->throw_on) throw std::logic_error("bad phase");
  };
  Ctx on_worker{&ran, 2};
  try {
    pool.run(task, &on_worker);
    ADD_FAILURE() << "run() returned";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "worker thread 2 of 3: a task failed: bad phase");
  }
  EXPECT_EQ(ran.load(), 3);  // run() waited for all three
  // The caller's own share throwing: its exception, after the workers are done.
  Ctx on_caller{&ran, 0};
  EXPECT_THROW(pool.run(task, &on_caller), std::logic_error);
  EXPECT_EQ(ran.load(), 6);
  // And the pool works on.
  Ctx none{&ran, -1};
  pool.run(task, &none);
  EXPECT_EQ(ran.load(), 9);
}

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define KUDAKU_UNDER_SANITIZER 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define KUDAKU_UNDER_SANITIZER 1
#endif
#endif

// In a child process whose address space has room for two more thread stacks only: the third
// worker cannot be created (std::system_error from std::thread). The constructor joins the two it
// started and throws; without that, their joinable std::threads would end the process in
// std::terminate (SIGABRT).
// The child's side: 0 when the pool's constructor threw std::system_error with no thread left.
int pool_in_a_small_address_space() {
  constexpr std::size_t kStack = std::size_t{64} << 20;
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, kStack);
  if (pthread_setattr_default_np(&attr) != 0) return 10;
  long pages = 0;
  std::ifstream("/proc/self/statm") >> pages;
  const auto used = static_cast<rlim_t>(pages) * static_cast<rlim_t>(sysconf(_SC_PAGESIZE));
  rlimit lim{};
  lim.rlim_cur = lim.rlim_max = used + 2 * kStack + kStack / 2;
  if (setrlimit(RLIMIT_AS, &lim) != 0) return 11;
  std::atomic<int> started{0};
  const int before = threads_of_this_process();
  try {
    WorkerPool pool(6, [&] { started.fetch_add(1); });
    return 12;  // all five were created: the limit did not hold
  } catch (const std::system_error&) {
  }
  if (started.load() < 1) return 13;
  return threads_of_this_process() == before ? 0 : 14;
}

TEST(WorkerPoolFailures, AThreadThatCannotBeCreatedLeavesNoThreadBehind) {
#ifdef KUDAKU_UNDER_SANITIZER
  GTEST_SKIP() << "the sanitizers reserve more address space than the limit this test sets";
#else
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(std::_Exit(pool_in_a_small_address_space()), ::testing::ExitedWithCode(0), "");
#endif
}

// The tool's friction (tests/core/test_friction.cpp): pressed and slid with stick-slip, on 1, 2
// and 3 threads (the box split, however small), the same bits at every step and no heap call.
TEST(Threads, FrictionIsTheSameOnOneTwoAndThreeThreadsAndDoesNotAllocate) {
  const SceneDesc s = test::FrictionRig::scene(0.6, 0.3);
  std::vector<State> end;
  for (const int n : {1, 2, 3}) {
    WorldOptions o = threads(n);
    o.parallel_min_masses = 0;
    World w(s, o);
    ASSERT_EQ(w.step_threads(), n);
    ASSERT_GT(w.model().friction_anchor_count(), 0u);
    w.step();  // the workers are running
    g_allocations = 0;
    g_counting = true;
    int slipped = 0;
    Vec3 last = Vec3::Zero();
    for (int k = 1; k < 1400; ++k) {
      w.set_tool_target(0, test::FrictionRig::target(k, 0.004, 0.01, 0.008), Quat::Identity());
      w.step();
      slipped += w.state().friction_tool_point[0] != last;
      last = w.state().friction_tool_point[0];
    }
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 0) << n << " threads";
    EXPECT_GT(slipped, 100) << n << " threads";  // it did slide
    end.push_back(w.state());
  }
  EXPECT_EQ(first_difference(end[0], end[1]), "");
  EXPECT_EQ(first_difference(end[0], end[2]), "");
}

// The same with a brittle box that breaks under the sliding tool: anchors moved off faces that
// left the surface, 1, 2 and 3 threads bit-identical, no heap call.
TEST(Threads, FrictionOnABreakingBodyIsTheSameOnEveryThreadCountAndDoesNotAllocate) {
  SceneDesc s = test::FrictionRig::scene(0.8, 0.6);
  s.bodies[0].material.k2_n_per_m = 8;
  s.bodies[0].material.yield_ratio = 1.01;
  s.bodies[0].material.break_ratio = 1.02;
  std::vector<State> end;
  for (const int n : {1, 2, 3}) {
    World w(s, threads(n));
    w.step();
    g_allocations = 0;
    g_counting = true;
    int faces = 0;
    std::uint64_t last = kNoAnchor;
    for (int k = 1; k < 2400; ++k) {
      w.set_tool_target(0, test::FrictionRig::target(k, 0.008, 0.02, 0.03), Quat::Identity());
      w.step();
      faces += w.state().friction_face[0] != last;
      last = w.state().friction_face[0];
    }
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 0) << n << " threads";
    EXPECT_GT(w.body_stats(0).broken, 20u) << n << " threads";
    EXPECT_GT(faces, 10) << n << " threads";  // the anchor moved from face to face
    EXPECT_TRUE(w.all_finite());
    end.push_back(w.state());
  }
  EXPECT_EQ(first_difference(end[0], end[1]), "");
  EXPECT_EQ(first_difference(end[0], end[2]), "");
}

}  // namespace
}  // namespace kudaku::core
