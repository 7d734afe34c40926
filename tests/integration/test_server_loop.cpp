// ServerLoop driven tick by tick over an in-process loopback domain: the safety contract, the
// allocation-free tick (WorldSnapshots included), the exact state of a WorldSnapshot, topology
// for late joiners.
#include <gtest/gtest.h>

#include <pthread.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <thread>

#include "alloc_probe.hpp"
#include "app/server_loop.hpp"
#include "app/world_snapshot.hpp"
#include "common/state_hash.hpp"
#include "dds/kudaku_dds.hpp"
#include "rt/sched.hpp"

namespace kudaku::server {
namespace {

namespace kd = kudaku::dds;

// Distinct per test (tests/dds uses 100 and up).
enum Domain : dds_domainid_t {
  kFreeSpace = 60,
  kContact,
  kClamp,
  kDisengaged,
  kWatchdog,
  kGarbage,
  kAllocFree,
  kLateTopology,
  kDrainedFreelist = 68,  // 69: SeveralToolsAtOnce
  kWritersLeaving = 70,
  kInlineOutputs = 71,
};

constexpr std::uint32_t kToolId = 1;  // poke.yaml: block is body 0, the tool body 1
constexpr double kTouchZ = 0.059;     // tool origin height where its tip meets the block [m]

struct Rig {
  explicit Rig(dds_domainid_t id, std::vector<std::string> sets = {})
      : domain(id, kd::loopback_config()), participant(domain) {
    config::ServerConfig cfg = config::load_server_config_file(
        std::string(KUDAKU_SOURCE_DIR) + "/config/server.yaml", sets);
    profile = make_profile(cfg.device);
    loop = std::make_unique<ServerLoop>(cfg, profile,
                                        load_scene_for_device(cfg.scene, {}, profile), participant);
    cmd_topic = std::make_unique<kd::Topic<kudaku_ToolCommand>>(participant);
    fb_topic = std::make_unique<kd::Topic<kudaku_ToolFeedback>>(participant);
    status_topic = std::make_unique<kd::Topic<kudaku_SimStatus>>(participant);
    cmd = std::make_unique<kd::Writer<kudaku_ToolCommand>>(*cmd_topic);
    // No requested deadline: a local reader's first missed deadline makes Cyclone allocate its
    // registration table inside the writer's dds_write, i.e. in the tick (the server's real
    // readers are in other processes, where that happens in Cyclone's receive thread).
    fb = std::make_unique<kd::Reader<kudaku_ToolFeedback>>(
        *fb_topic, kd::Qos(kd::preset_qos(kd::QosPreset::kFeedback)).deadline(DDS_INFINITY));
    status = std::make_unique<kd::Reader<kudaku_SimStatus>>(*status_topic);
    start = loop->world().state().tool_target_position_m[0];
  }

  void send(double x, double y, double z, bool engaged = true, std::array<double, 4> q = {1, 0, 0, 0},
            std::uint64_t seq = 0) {
    kudaku_ToolCommand c{};
    c.tool_id = kToolId;
    c.seq = seq != 0 ? seq : ++next_seq;
    c.client_time_ns = static_cast<std::int64_t>(c.seq);
    c.position[0] = x;
    c.position[1] = y;
    c.position[2] = z;
    for (int i = 0; i < 4; ++i) c.orientation[i] = q[static_cast<std::size_t>(i)];
    c.engaged = engaged;
    ASSERT_EQ(cmd->write(c), DDS_RETCODE_OK);
    // Local delivery: wait (generously) until the server's reader has it, not a sleep.
  }

  /// One tick; returns its feedback (waits for the in-process delivery).
  kudaku_ToolFeedback tick() {
    loop->tick(0);
    EXPECT_TRUE(loop->flush_outputs());  // the output thread wrote its feedback and status
    kudaku_ToolFeedback out{};
    const dds_time_t deadline = dds_time() + DDS_SECS(10);
    while (fb->take_latest(out) != 1) {
      if (dds_time() > deadline) {
        ADD_FAILURE() << "no feedback";
        break;
      }
      fb->wait(DDS_MSECS(100));
    }
    return out;
  }

  kudaku_SimStatus last_status() {
    kudaku_SimStatus s{};
    status->take_latest(s);
    return s;
  }

  kd::Domain domain;
  kd::Participant participant;
  haptics::DeviceProfile profile;
  std::unique_ptr<ServerLoop> loop;
  std::unique_ptr<kd::Topic<kudaku_ToolCommand>> cmd_topic;
  std::unique_ptr<kd::Topic<kudaku_ToolFeedback>> fb_topic;
  std::unique_ptr<kd::Topic<kudaku_SimStatus>> status_topic;
  std::unique_ptr<kd::Writer<kudaku_ToolCommand>> cmd;
  std::unique_ptr<kd::Reader<kudaku_ToolFeedback>> fb;
  std::unique_ptr<kd::Reader<kudaku_SimStatus>> status;
  core::Vec3 start;
  std::uint64_t next_seq = 0;
};

double norm3(const double* v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

// Lowers the tool at 0.05 m/s to `z` and holds it there; returns the feedback of the last tick.
kudaku_ToolFeedback press_to(Rig& r, double z, int hold_ticks) {
  double cz = r.loop->world().state().tool_target_position_m[0].z();
  kudaku_ToolFeedback fb{};
  while (cz > z) {
    cz = std::max(z, cz - 0.05e-3);
    r.send(r.start.x(), r.start.y(), cz);
    fb = r.tick();
  }
  for (int i = 0; i < hold_ticks; ++i) {
    r.send(r.start.x(), r.start.y(), z);
    fb = r.tick();
  }
  return fb;
}

TEST(ServerLoop, FreeSpaceGivesZeroForceAndEchoesTheSeq) {
  Rig r(kFreeSpace);
  kudaku_ToolFeedback fb{};
  for (int k = 0; k < 400; ++k) {
    r.send(r.start.x(), r.start.y(), r.start.z());
    fb = r.tick();
    EXPECT_EQ(fb.applied_seq, r.next_seq);  // the command received before the tick
    EXPECT_EQ(fb.tick, static_cast<std::uint64_t>(k + 1));
    EXPECT_LT(norm3(fb.force), 1e-9);
    EXPECT_EQ(fb.contact_count, 0u);
    // The first command claims the tool; the force ramps in over safety.engage_ramp (0.25 s).
    if (k < 240) {
      EXPECT_TRUE(fb.flags & kudaku_TOOL_FLAG_ENGAGING) << k;
    }
  }
  EXPECT_EQ(fb.flags, 0u);
  EXPECT_EQ(fb.applied_client_time_ns, static_cast<std::int64_t>(r.next_seq));
}

TEST(ServerLoop, InContactTheForcePushesBackAndGrowsWithDepth) {
  Rig r(kContact);
  const kudaku_ToolFeedback shallow = press_to(r, kTouchZ - 0.003, 300);
  const kudaku_ToolFeedback deep = press_to(r, kTouchZ - 0.006, 300);
  EXPECT_GT(shallow.contact_count, 0u);
  EXPECT_GT(shallow.force[2], 0.0);  // the tool went down (-z): pushed back up
  EXPECT_GT(deep.force[2], shallow.force[2]);
  EXPECT_GT(deep.force[2], 2.0 * std::abs(deep.force[0]));
  EXPECT_GT(deep.force[2], 2.0 * std::abs(deep.force[1]));
  EXPECT_LE(norm3(deep.force), r.profile.max_force_n + 1e-9);
  std::printf("force at 3 mm: %.3f N, at 6 mm: %.3f N\n", shallow.force[2], deep.force[2]);
}

TEST(ServerLoop, NeverAboveTheClamp) {
  Rig r(kClamp, {"device.max_force=0.1"});
  double worst = 0;
  bool clamped = false;
  double cz = r.start.z();
  for (int k = 0; k < 800; ++k) {
    cz = std::max(kTouchZ - 0.006, cz - 0.05e-3);
    r.send(r.start.x(), r.start.y(), cz);
    const kudaku_ToolFeedback fb = r.tick();
    worst = std::max(worst, norm3(fb.force));
    clamped = clamped || (fb.flags & kudaku_TOOL_FLAG_CLAMPED);
  }
  EXPECT_TRUE(clamped);
  EXPECT_LE(worst, 0.1 + 1e-12);
  EXPECT_GT(worst, 0.09);
}

TEST(ServerLoop, DisengagedGivesZero) {
  Rig r(kDisengaged);
  kudaku_ToolFeedback fb = press_to(r, kTouchZ - 0.005, 100);
  ASSERT_GT(fb.force[2], 0.05);
  r.send(r.start.x(), r.start.y(), kTouchZ - 0.005, /*engaged=*/false);
  fb = r.tick();
  EXPECT_EQ(norm3(fb.force), 0.0);
  EXPECT_EQ(norm3(fb.torque), 0.0);
  EXPECT_TRUE(fb.flags & kudaku_TOOL_FLAG_DISENGAGED);
}

TEST(ServerLoop, WatchdogRampsToZeroWhenCommandsStop) {
  Rig r(kWatchdog);
  kudaku_ToolFeedback fb = press_to(r, kTouchZ - 0.005, 100);
  const double pressed = fb.force[2];
  ASSERT_GT(pressed, 0.05);
  // No more commands: 10 ms of full output, then a 10 ms ramp to zero; then the tool is free.
  double prev = pressed;
  for (int k = 1; k <= 40; ++k) {
    fb = r.tick();
    if (k > 11 && k <= 20) {
      EXPECT_TRUE(fb.flags & kudaku_TOOL_FLAG_WATCHDOG) << k;
    }
    if (k > 11) {
      EXPECT_LE(norm3(fb.force), prev + 1e-12) << k;
    }
    if (k > 21) {
      EXPECT_TRUE(fb.flags & kudaku_TOOL_FLAG_UNOWNED) << k;
      EXPECT_EQ(norm3(fb.force), 0.0) << k;
    }
    prev = norm3(fb.force);
  }
  EXPECT_EQ(norm3(fb.force), 0.0);
  EXPECT_EQ(r.loop->watchdog_events(), 1u);
  r.loop->tick(0);
  ASSERT_TRUE(r.loop->flush_outputs());
  EXPECT_EQ(r.last_status().watchdog_events, 1u);
}

TEST(ServerLoop, GarbageCommandsAreCountedAndNeverReachThePhysics) {
  Rig r(kGarbage);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  r.send(r.start.x(), r.start.y(), r.start.z());
  r.tick();
  const std::uint64_t good_seq = r.next_seq;
  r.send(nan, 0, 0.05);
  kudaku_ToolFeedback fb = r.tick();
  EXPECT_TRUE(fb.flags & kudaku_TOOL_FLAG_REJECTED_INPUT);
  EXPECT_EQ(fb.applied_seq, good_seq);
  r.send(0, inf, 0.05);
  r.tick();
  r.send(0, 0, 0.05, true, {0, 0, 0, 0});  // zero quaternion
  r.tick();
  r.send(0, 0, 0.05, true, {0.7, 0.7, 0.7, 0});  // far from unit
  r.tick();
  r.send(5.0, 0, 0.05);  // outside the workspace
  r.tick();
  r.send(0, 0, 0.05, true, {1, 0, 0, 0}, 1);  // stale seq
  r.tick();
  // Garbage for a tool that does not exist.
  kudaku_ToolCommand bogus{};
  bogus.tool_id = 0;  // the block, not a tool
  bogus.seq = 99;
  bogus.orientation[0] = 1;
  ASSERT_EQ(r.cmd->write(bogus), DDS_RETCODE_OK);
  r.tick();
  const core::Vec3 target = r.loop->world().state().tool_target_position_m[0];
  EXPECT_EQ(target, r.start);  // none of it moved the tool
  EXPECT_TRUE(r.loop->world().all_finite());
  r.loop->tick(0);
  ASSERT_TRUE(r.loop->flush_outputs());
  EXPECT_EQ(r.last_status().rejected_commands, 7u);
  // And it keeps serving a good client.
  r.send(r.start.x(), r.start.y(), r.start.z() - 0.0005);
  fb = r.tick();
  EXPECT_EQ(fb.applied_seq, r.next_seq);
  EXPECT_FALSE(fb.flags & kudaku_TOOL_FLAG_REJECTED_INPUT);
}

TEST(ServerLoop, TheTickDoesNotAllocate) {
  // A WorldSnapshot every 50 ticks as well: the tick copies the whole state for the snapshot
  // thread (alone: the first copy waits untaken and the later ones are deferred).
  Rig r(kAllocFree, {"state_every=10", "profile_every=50", "snapshot_every=0.05"});
  kd::Topic<kudaku_WorldSnapshot> snapshot_topic(r.participant);
  kd::Reader<kudaku_WorldSnapshot> snapshots(snapshot_topic, 4);
  double cz = r.start.z();
  auto step = [&](bool probe, dds::test::AllocCounts& total) {
    cz = std::max(kTouchZ - 0.004, cz - 0.05e-3);  // into contact: contacts, the snapshot, all
    r.send(r.start.x(), r.start.y(), cz);
    if (probe) {
      dds::test::AllocProbe p;
      r.loop->tick(0);
      total.allocations += p.counts().allocations;
      total.frees += p.counts().frees;
    } else {
      r.loop->tick(0);
    }
    ASSERT_TRUE(r.loop->flush_outputs());  // outside the probe: the output thread's wait
    kudaku_ToolFeedback fb{};
    r.fb->take_latest(fb);
  };
  constexpr int kTicks = 1000;
  dds::test::AllocCounts warm, alone, beside_worker;

  // The tick on its own (the worker stopped; the tick still hands its snapshots and profile
  // windows over): no heap call at all.
  for (int k = 0; k < 300; ++k) step(false, warm);
  for (int k = 0; k < kTicks; ++k) step(true, alone);
  EXPECT_EQ(alone.allocations, 0u);
  EXPECT_EQ(alone.frees, 0u);
  EXPECT_EQ(r.loop->world_snapshots_handed_off(), 1u) << "the first copy is handed off and waits";

  // Beside the worker thread, whose BodyState and SimProfile writes run concurrently with the
  // ticks: the tick writes nothing itself (its ToolFeedback and SimStatus go to the output
  // thread), so none either.
  r.loop->start_worker();
  for (int k = 0; k < 300; ++k) step(false, warm);
  for (int k = 0; k < kTicks; ++k) step(true, beside_worker);
  r.loop->stop_worker();
  // The snapshot thread took and wrote them meanwhile (1300 ticks, 26 due; how many it took
  // depends on how often it ran beside ticks that come as fast as the test can make them: a due
  // snapshot waits for it, counted as deferred, and a later multiple then adds none).
  EXPECT_GE(r.loop->world_snapshots_written(), 1u);
  EXPECT_EQ(r.loop->world_snapshot_write_failures(), 0u);
  EXPECT_EQ(beside_worker.allocations, 0u);
  EXPECT_EQ(beside_worker.frees, 0u);
  std::printf("heap calls in %d ticks: alone %llu/%llu, beside the worker %llu/%llu "
              "(allocations/frees); WorldSnapshots written %llu\n",
              kTicks, static_cast<unsigned long long>(alone.allocations),
              static_cast<unsigned long long>(alone.frees),
              static_cast<unsigned long long>(beside_worker.allocations),
              static_cast<unsigned long long>(beside_worker.frees),
              static_cast<unsigned long long>(r.loop->world_snapshots_written()));
  EXPECT_GT(r.loop->world().tool_wrench(0).contacts, 0u);
}

// Cyclone keeps the nodes of every writer's history in one freelist that all threads share,
// four magazines picked by a hash of each thread's stack address (dds_whc.c, q_freelist.c), and
// a ToolFeedback write takes a node for its deadline (insert_sample_in_whc). When another
// thread on the tick's magazine holds nodes (a reliable writer whose samples wait for
// acknowledgements, a transient-local one) and none is left, dds_write mallocs one: the
// allocations of the strict soak that remained after the pooled sertype. Here the thread that
// ticks drains the freelist itself (a transient-local writer keeps one node for each new
// instance it writes) and takes one more node before every tick: a tick that wrote its
// ToolFeedback with dds_write allocates on each tick (1000 in 1000); the tick that hands its
// outputs to the output thread makes no heap call, and its feedback still arrives.
TEST(ServerLoop, TheTickMakesNoHeapCallWhenCyclonesWriterHistoryFreelistIsEmpty) {
  Rig r(kDrainedFreelist);
  dds_qos_t* qos = dds_create_qos();
  dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1);
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  const dds_entity_t topic = dds_create_topic(r.participant.handle(), &kudaku_ToolFeedback_desc,
                                              "kudaku_test/WriterHistoryDrain", qos, nullptr);
  ASSERT_GT(topic, 0) << dds_strretcode(topic);
  const dds_entity_t drain = dds_create_writer(r.participant.handle(), topic, qos, nullptr);
  dds_delete_qos(qos);
  ASSERT_GT(drain, 0) << dds_strretcode(drain);
  std::uint32_t next_instance = 1000;
  auto hold_a_node = [&] {  // a new instance: its node stays in the writer's history
    kudaku_ToolFeedback k{};
    k.tool_id = next_instance++;
    ASSERT_EQ(dds_write(drain, &k), DDS_RETCODE_OK);
  };
  // More than the freelist can hold (8192): whatever it had is taken now.
  for (int k = 0; k < 10000; ++k) hold_a_node();
  double cz = r.start.z();
  constexpr int kTicks = 1000;
  dds::test::AllocCounts total;
  std::uint64_t arrived = 0;
  for (int k = 0; k < kTicks; ++k) {
    cz = std::max(kTouchZ - 0.004, cz - 0.05e-3);
    r.send(r.start.x(), r.start.y(), cz);
    hold_a_node();
    {
      dds::test::AllocProbe p;
      r.loop->tick(0);
      total.allocations += p.counts().allocations;
      total.frees += p.counts().frees;
    }
    ASSERT_TRUE(r.loop->flush_outputs());
    kudaku_ToolFeedback fb{};
    if (r.fb->take_latest(fb) == 1 && fb.tick == r.loop->world().state().tick) ++arrived;
  }
  std::printf("heap calls in %d ticks with the writer-history freelist drained: %llu/%llu "
              "(allocations/frees)\n", kTicks, static_cast<unsigned long long>(total.allocations),
              static_cast<unsigned long long>(total.frees));
  EXPECT_EQ(total.allocations, 0u);
  EXPECT_EQ(total.frees, 0u);
  EXPECT_EQ(arrived, static_cast<std::uint64_t>(kTicks));
  EXPECT_EQ(r.loop->write_failures(), 0u);
  EXPECT_EQ(r.loop->outputs_written(), r.loop->outputs_handed_off());
  EXPECT_EQ(r.loop->output_delay().count(), r.loop->outputs_written());  // each write measured
  EXPECT_GT(r.loop->world().tool_wrench(0).contacts, 0u);
  dds_delete(drain);
  dds_delete(topic);
}

// The tick's command intake never hands anything back to Cyclone: every tick here a hostile
// participant disposes and unregisters a tool id that is not in the scene (a notice, which
// carries no data, so the reception filter cannot drop it: it creates an instance in the
// server's reader), and every 100 ticks the device's writer leaves and a new one takes over.
// Taken in the tick, each notice freed its instance there (dds_rhc_default.c,
// free_empty_instance), and a taken command returned its buffer to Cyclone's serdata freelist
// from the tick's thread (q_freelist.c: a magazine is malloc'd when that thread's is full).
// Read in the tick and taken by the publisher, the tick makes no heap call, every tick's
// command is applied once its writer owns the tool, and the notices are released. A new writer
// claims the tool when the old one is seen gone: by its unregister notice in the tick's read, or,
// when the new writer's first command already replaced that notice in the instance, by the
// publisher seeing the old writer unmatched, a round of the publisher later; until then its
// commands are foreign. After a swap the test ticks at about 1 kHz, as a server does, until the
// claim, so the publisher's round is not outrun by ticks that come as fast as the test can make
// them.
TEST(ServerLoop, TheTickMakesNoHeapCallWhenWritersLeaveOrDisposeInstances) {
  Rig r(kWritersLeaving);
  kd::Participant hostile_participant(r.domain);
  kd::Topic<kudaku_ToolCommand> hostile_topic(hostile_participant);
  kd::Writer<kudaku_ToolCommand> hostile(hostile_topic);
  r.loop->start_worker();
  double cz = r.start.z();
  constexpr int kTicks = 1000;
  dds::test::AllocCounts total;
  std::uint32_t next_unknown = 5000;
  int applied = 0, writers = 1, claims = 1, missed_after_claim = 0;
  bool claimed = true;
  auto notice = [&] {
    kudaku_ToolCommand c{};
    c.tool_id = next_unknown++;
    c.orientation[0] = 1;
    ASSERT_EQ(dds_dispose(hostile.handle(), &c), DDS_RETCODE_OK);
    ASSERT_EQ(dds_unregister_instance(hostile.handle(), &c), DDS_RETCODE_OK);
  };
  for (int k = 0; k < 200; ++k) {  // warm-up
    r.send(r.start.x(), r.start.y(), cz);
    notice();  // delivered in-process before the write returns
    r.tick();
  }
  for (int k = 0; k < kTicks; ++k) {
    if (k % 100 == 50) {  // the device's writer leaves; a new one (a new session) goes on
      r.cmd = std::make_unique<kd::Writer<kudaku_ToolCommand>>(*r.cmd_topic);
      r.next_seq = 0;
      ++writers;
      claimed = false;
    }
    cz = std::max(kTouchZ - 0.004, cz - 0.05e-3);
    r.send(r.start.x(), r.start.y(), cz);
    notice();  // delivered in-process before the write returns
    {
      dds::test::AllocProbe p;
      r.loop->tick(0);
      total.allocations += p.counts().allocations;
      total.frees += p.counts().frees;
    }
    ASSERT_TRUE(r.loop->flush_outputs());
    kudaku_ToolFeedback fb{};
    const bool ok = r.fb->take_latest(fb) == 1 && fb.applied_seq == r.next_seq;
    if (ok) {
      ++applied;
      if (!claimed) ++claims;
      claimed = true;
    } else if (claimed) {
      ++missed_after_claim;
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  r.loop->stop_worker();
  std::printf("heap calls in %d ticks with a notice each and %d writers: %llu/%llu "
              "(allocations/frees); %d ticks applied their command (%d claims); %llu samples released\n",
              kTicks, writers, static_cast<unsigned long long>(total.allocations),
              static_cast<unsigned long long>(total.frees), applied, claims,
              static_cast<unsigned long long>(r.loop->command_samples_released()));
  EXPECT_EQ(total.allocations, 0u);
  EXPECT_EQ(total.frees, 0u);
  EXPECT_EQ(claims, writers) << "every new writer claimed the tool within its 100 ticks";
  EXPECT_EQ(missed_after_claim, 0) << "a command of the owner not applied";
  // Every notice but the few the last rounds had not read yet, taken off the tick.
  EXPECT_GE(r.loop->command_samples_released(), static_cast<std::uint64_t>(kTicks));
}

// ServerLoop::run with the output thread not real-time (this test's thread is SCHED_OTHER, so
// the output thread that follows it is too): the thread that runs the ticks writes each tick's
// ToolFeedback and SimStatus itself, right after the tick, so none waits for a second thread to
// be scheduled; every set the ticks queued is written, in order, and the last one reaches the
// device. Under SCHED_FIFO the output thread writes them (the soak's --rt runs).
TEST(ServerLoop, WithoutRealTimeTheTickingThreadWritesEveryTicksOutputsAfterTheTick) {
  Rig r(kInlineOutputs);
  const bool caller_real_time = rt::is_real_time(pthread_self());
  r.send(r.start.x(), r.start.y(), r.start.z());
  const std::atomic<bool> stop{false};
  constexpr std::uint64_t kTicks = 200;
  r.loop->run(stop, kTicks);
  EXPECT_EQ(r.loop->outputs_inline(), !caller_real_time);
  ASSERT_TRUE(r.loop->flush_outputs());
  EXPECT_EQ(r.loop->outputs_handed_off(), kTicks);
  EXPECT_EQ(r.loop->outputs_written(), kTicks);
  EXPECT_EQ(r.loop->outputs_dropped(), 0u);
  kudaku_ToolFeedback fb{};
  const dds_time_t deadline = dds_time() + DDS_SECS(10);
  while (r.fb->take_latest(fb) != 1 && dds_time() < deadline) r.fb->wait(DDS_MSECS(100));
  EXPECT_EQ(fb.tick, kTicks) << "the last tick's feedback is the newest the device has";
  EXPECT_NE(r.loop->summary().find(caller_real_time ? "written by the output thread"
                                                     : "written by the tick's thread after each tick"),
            std::string::npos)
      << r.loop->summary();
}

// The WorldSnapshot of a tick is that tick's state exactly: the state the tick's SimStatus hashed,
// every field bit for bit, with the scene it belongs to; and it comes at every multiple of
// snapshot_every.
TEST(ServerLoop, AWorldSnapshotIsTheExactStateOfItsTick) {
  Rig r(static_cast<dds_domainid_t>(184), {"snapshot_every=0.02"});
  kd::Topic<kudaku_WorldSnapshot> topic(r.participant);
  kd::Reader<kudaku_WorldSnapshot> reader(topic, 4);
  core::State at20;
  std::uint64_t hash20 = 0;
  double cz = r.start.z();
  for (int k = 0; k < 30; ++k) {  // the snapshot thread is not running: tick 20's copy waits
    cz -= 0.05e-3;
    r.send(r.start.x(), r.start.y(), cz);
    r.tick();
    if (r.loop->world().state().tick == 20) {
      at20 = r.loop->world().state();
      hash20 = r.last_status().state_hash;
    }
  }
  ASSERT_EQ(at20.tick, 20u);
  ASSERT_EQ(hash20, state_hash(at20));
  r.loop->start_worker();
  kd::Sample<kudaku_WorldSnapshot> got;
  bool arrived = false;
  const dds_time_t deadline = dds_time() + DDS_SECS(10);
  while (!arrived && dds_time() < deadline) {
    reader.wait(DDS_MSECS(100));
    arrived = reader.take_latest(*got) == 1;
  }
  r.loop->stop_worker();
  ASSERT_TRUE(arrived) << "no WorldSnapshot arrived";
  const WorldSnapshotData d = decode_snapshot(*got);
  EXPECT_EQ(d.tick, 20u);
  EXPECT_EQ(d.reason, kudaku_SNAPSHOT_PERIODIC);
  EXPECT_EQ(d.generation, 0u);
  EXPECT_EQ(d.state_hash, hash20);
  EXPECT_TRUE(d.state == at20) << core::first_difference(d.state, at20);
  EXPECT_EQ(d.scene.yaml, r.loop->scene().yaml);
  EXPECT_EQ(d.scene.overrides, r.loop->scene().overrides);
  EXPECT_EQ(d.scene.dt, r.loop->world().model().dt_s);
}

TEST(ServerLoop, ALateSubscriberReceivesTheTopology) {
  Rig r(kLateTopology);
  for (int k = 0; k < 50; ++k) r.loop->tick(0);
  // A second participant joining after the server published.
  kd::Participant late(r.domain);
  kd::Topic<kudaku_BodyTopology> topic(late);
  kd::Reader<kudaku_BodyTopology> reader(topic, 8);
  std::vector<bool> seen(2, false);
  bool tool_flag = false;
  const dds_time_t deadline = dds_time() + DDS_SECS(10);
  while (!(seen[0] && seen[1]) && dds_time() < deadline) {
    reader.wait(DDS_MSECS(200));
    if (reader.take_latest_per_key() > 0) {
      for (const kudaku_BodyTopology& t : reader.latest()) {
        if (t.body_id < 2) seen[t.body_id] = true;
        if (t.body_id == kToolId) tool_flag = t.is_tool;
        EXPECT_EQ(t.rest_lengths._length, t.springs._length);
      }
    }
  }
  EXPECT_TRUE(seen[0]);
  EXPECT_TRUE(seen[1]);
  EXPECT_TRUE(tool_flag);
}

}  // namespace
}  // namespace kudaku::server

namespace kudaku::server {
namespace {

// Two tools in one scene: each is driven by its own commands and gets its own feedback.
TEST(ServerLoop, SeveralToolsAtOnce) {
  const std::string dir = ::testing::TempDir();
  const std::string scene = dir + "/two_tools.yaml";
  {
    std::FILE* f = std::fopen(scene.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs(R"(name: two_tools
materials:
  block: {k1: 45, k2: 0.45, gamma: 0.01, yield_ratio: 1.2, break_ratio: 1.4}
  stylus: {k1: 200, k2: 2.0, gamma: 0.01, yield_ratio: 1.5, break_ratio: 2.0}
bodies:
  - {name: block, material: block, shape: {box: {masses: [6, 6, 4]}}, position: [0, 0, 0.008165]}
  - name: left
    material: stylus
    shape: {capsule: {radius: 0.01, length: 0.04}}
    position: [0.0021, -0.0013, 0.07]
    tool: {}
  - name: right
    material: stylus
    shape: {capsule: {radius: 0.01, length: 0.04}}
    position: [0.3, 0.0, 0.07]
    tool: {}
)", f);
    std::fclose(f);
  }
  kd::Domain domain(69, kd::loopback_config());
  kd::Participant participant(domain);
  config::ServerConfig cfg = config::load_server_config_file(
      std::string(KUDAKU_SOURCE_DIR) + "/config/server.yaml", {});
  cfg.scene = scene;
  const haptics::DeviceProfile profile = make_profile(cfg.device);
  ServerLoop loop(cfg, profile, load_scene_for_device(cfg.scene, {}, profile), participant);
  ASSERT_EQ(loop.world().model().tools.size(), 2u);
  kd::Topic<kudaku_ToolCommand> cmd_topic(participant);
  kd::Topic<kudaku_ToolFeedback> fb_topic(participant);
  kd::Writer<kudaku_ToolCommand> cmd(cmd_topic);
  kd::Reader<kudaku_ToolFeedback> fb(fb_topic, 8);

  // Tool 1 ("left", body 1) presses 4 mm into the block; tool 2 ("right", body 2) moves in free
  // space. Each command carries its own seq range.
  const double touch_z = 0.059;
  double z1 = 0.07;
  std::uint64_t seq = 0;
  kudaku_ToolFeedback last[3]{};
  for (int k = 0; k < 900; ++k) {
    z1 = std::max(touch_z - 0.004, z1 - 0.05e-3);
    for (const std::uint32_t id : {1u, 2u}) {
      kudaku_ToolCommand c{};
      c.tool_id = id;
      c.seq = (id == 1 ? 1000000 : 2000000) + ++seq;
      c.position[0] = id == 1 ? 0.0021 : 0.3 + 1e-5 * k;
      c.position[1] = id == 1 ? -0.0013 : 0.0;
      c.position[2] = id == 1 ? z1 : 0.07;
      c.orientation[0] = 1;
      c.engaged = true;
      ASSERT_EQ(cmd.write(c), DDS_RETCODE_OK);
    }
    loop.tick(0);
    ASSERT_TRUE(loop.flush_outputs());
    // Wait for both tools' feedback of this tick.
    bool got[3] = {false, false, false};
    const dds_time_t deadline = dds_time() + DDS_SECS(10);
    while (!(got[1] && got[2])) {
      ASSERT_LT(dds_time(), deadline) << "feedback of both tools at tick " << k;
      if (fb.take_latest_per_key() > 0) {
        for (const kudaku_ToolFeedback& s : fb.latest()) {
          if (s.tool_id == 1 || s.tool_id == 2) {
            last[s.tool_id] = s;
            got[s.tool_id] = s.tick == loop.world().state().tick;
          }
        }
      } else {
        fb.wait(DDS_MSECS(50));
      }
    }
  }
  // Each feedback echoes the seq of its own tool's command.
  EXPECT_GE(last[1].applied_seq, 1000000u);
  EXPECT_LT(last[1].applied_seq, 2000000u);
  EXPECT_GE(last[2].applied_seq, 2000000u);
  // The pressing tool is pushed back up; the free one feels (almost) nothing.
  EXPECT_GT(last[1].force[2], 0.01);
  EXPECT_GT(last[1].contact_count, 0u);
  EXPECT_LT(norm3(last[2].force), 1e-3);
  EXPECT_EQ(last[2].contact_count, 0u);
}

}  // namespace
}  // namespace kudaku::server
