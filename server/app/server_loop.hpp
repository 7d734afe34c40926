// The live server's loop object: the running scene (World, tool channels, buffers), its DDS
// endpoints, a publisher thread and the control plane. Built in the init phase (everything
// allocated there); then tick() is the run phase's unit of work, callable tick by tick from a
// test without any clock, and run() drives it from the absolute-deadline clock
// (docs/server.md, docs/architecture.md, docs/safety.md).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "app/command_intake.hpp"
#include "app/scene_loading.hpp"
#include "config/server_config.hpp"
#include "core/world.hpp"
#include "dds/kudaku_dds.hpp"
#include "haptics/device_profile.hpp"
#include "rt/doorbell.hpp"
#include "rt/histogram.hpp"
#include "rt/log_queue.hpp"
#include "rt/spsc_queue.hpp"
#include "rt/spsc_ring.hpp"

namespace kudaku::server {

class ControlPlane;

/// One line of the command log: the pose the world was commanded with before stepping `tick`.
struct CommandLogRecord {
  std::uint64_t tick;
  std::uint32_t tool;  ///< index into model().tools
  std::uint8_t engaged;
  double position[3];
  double orientation[4];
};

/// What the control plane asks the tick to do (carried out between two ticks' work, at most
/// kActionsPerTick a tick), and the tick's answer.
struct ControlAction {
  enum class Kind : std::uint8_t { kPause, kResume, kSwap, kSnapshot };
  Kind kind = Kind::kPause;
  std::uint64_t id = 0;
  PreparedScene* scene = nullptr;  ///< kSwap: the scene to swap in (owned by the queue's reader)
};
struct ControlAck {
  std::uint64_t id = 0;
  std::uint64_t effective_tick = 0;
  std::uint32_t generation = 0;
  PreparedScene* retired = nullptr;  ///< kSwap: the scene swapped out, for the control plane to free
};

class ServerLoop {
 public:
  static constexpr int kActionsPerTick = 4;

  ServerLoop(const config::ServerConfig& config, const haptics::DeviceProfile& profile,
             LoadedScene scene, const dds::Participant& participant);
  ~ServerLoop();
  ServerLoop(const ServerLoop&) = delete;
  ServerLoop& operator=(const ServerLoop&) = delete;

  /// Writes a per-tick command log to `file` (kept open by the caller), with its header. From the
  /// next tick on; stops at a reset or scene load (the log then describes generation 0 only).
  /// Write failures are counted (command_log_write_errors) and reported.
  void open_command_log(std::FILE* file);

  /// Starts / stops the publisher thread (logging, command log, BodyState, SimProfile,
  /// LoopStats, owner GUIDs) and the snapshot thread (WorldSnapshot).
  void start_worker();
  void stop_worker();
  /// Starts / stops the control plane's thread (SimControlRequest, scene loading).
  void start_control();
  void stop_control();

  /// The run-phase tick, the steps of docs/architecture.md, "One tick". Never allocates, blocks
  /// or throws.
  void tick(std::int64_t wake_lateness_ns) noexcept;

  /// One pass of the control plane in the calling thread (what its thread does every period):
  /// answers the tick's acknowledgements, starts and finishes scene loads, takes a bounded number
  /// of requests. For tests that drive tick() themselves; never blocks.
  void service_control();

  /// The clock loop: tick at t0 + k * period until `stop` or `max_ticks` loop ticks (0: no
  /// limit). Overruns are counted and skipped, never burst. The tick's outputs are written by the
  /// output thread when it runs real-time (SCHED_FIFO or SCHED_RR, one level below the tick, on
  /// its CPU); otherwise (the tick is not real-time, or the output thread could not follow it)
  /// by the calling thread right after each tick, outside it (outputs_inline()).
  void run(const std::atomic<bool>& stop, std::uint64_t max_ticks = 0);

  /// At shutdown, from the tick's thread after run(): a zero-force ToolFeedback for every tool
  /// (flag HOLD) and a SimStatus with RUN_STATE_STOPPING, handed to the output thread, and waits
  /// (at most 1 s) until it has written them.
  void stop_outputs() noexcept;

  /// Waits until the output thread has written what the last tick handed it (ToolFeedback and
  /// SimStatus), at most `timeout_ns`; false on the timeout (with outputs_inline(): writes them
  /// in the calling thread). Not for the tick: for the thread that drives tick() in a test, and
  /// for stop_outputs.
  bool flush_outputs(std::int64_t timeout_ns = 1'000'000'000) noexcept;

  /// True once run() found the output thread not real-time: the thread that runs the ticks then
  /// writes each tick's outputs itself, right after the tick (so a device receives every tick's
  /// feedback without waiting for a second thread to be scheduled); the output thread is stopped.
  bool outputs_inline() const { return outputs_inline_; }

  /// What the loop has measured, for the shutdown summary.
  std::string summary() const;

  /// The heap calls run()'s ticks made, when the program counts them (tests/soak's
  /// kudaku-server-probed); false otherwise.
  static bool tick_heap_calls(std::uint64_t& allocations, std::uint64_t& frees);
  /// The same since the program was asked to mark a moment (kudaku-server-probed: SIGUSR1).
  static bool tick_heap_calls_since_mark(std::uint64_t& allocations, std::uint64_t& frees);

  /// The other long-lived threads whose heap calls such a program counts, a round of their loop
  /// at a time (the publisher's and the control plane's; their sleeps are outside the rounds).
  enum class ProbedThread : int { kPublisher = 1, kControl = 2, kOutput = 3 };
  static void probe_round_begin(ProbedThread thread) noexcept;
  static void probe_round_end(ProbedThread thread) noexcept;
  /// Their heap calls in all and since the mark, as for the tick; false when not counted.
  static bool thread_heap_calls(ProbedThread thread, std::uint64_t& allocations, std::uint64_t& frees);
  static bool thread_heap_calls_since_mark(ProbedThread thread, std::uint64_t& allocations,
                                           std::uint64_t& frees);

  const core::World& world() const { return *current_->world; }
  const LoadedScene& scene() const { return current_->scene; }
  std::uint64_t loop_ticks() const { return loop_ticks_; }
  std::uint64_t rejected_commands() const;
  std::uint64_t watchdog_events() const;
  /// Writes of the tick's outputs that failed, or never happened: the output thread's failed
  /// writes plus the ToolFeedback and SimStatus of the ticks whose outputs found the output queue
  /// full and were dropped (outputs_dropped).
  std::uint64_t write_failures() const {
    return output_write_failures_.load(std::memory_order_relaxed) + outputs_dropped();
  }
  /// Samples of the ticks whose outputs found the output queue full (the output thread
  /// kOutputQueue sets behind), so the tick dropped them: its tools' ToolFeedback and the SimStatus.
  std::uint64_t outputs_dropped() const { return outputs_dropped_.load(std::memory_order_relaxed); }
  /// Output sets (one tick's ToolFeedback and SimStatus) the tick queued / the output thread (or,
  /// with outputs_inline(), the ticking thread) wrote (a dropped set is not queued).
  std::uint64_t outputs_handed_off() const { return outputs_published_.load(std::memory_order_relaxed); }
  std::uint64_t outputs_written() const { return outputs_sets_written_.load(std::memory_order_relaxed); }
  /// WorldSnapshots handed to the snapshot thread / written by it / failed to write.
  std::uint64_t world_snapshots_handed_off() const { return world_snapshots_handed_off_; }
  std::uint64_t world_snapshots_written() const { return world_snapshots_written_.load(); }
  std::uint64_t world_snapshot_write_failures() const { return world_snapshot_write_failures_.load(); }
  std::uint64_t command_log_write_errors() const { return command_log_write_errors_.load(); }
  /// ToolCommand samples the publisher took off the tick (read by the tick, of instances whose
  /// writers left; CommandIntake::release_read).
  std::uint64_t command_samples_released() const { return intake_.released(); }
  std::uint32_t generation() const { return generation_; }
  bool paused() const { return paused_; }
  bool faulted() const { return faulted_; }
  /// The tool channel of body `tool_id` (nullptr: not a tool), for tests and the summary.
  const ToolChannel* tool(std::uint32_t tool_id) const;
  const rt::Histogram& lateness() const { return lateness_; }
  const rt::Histogram& compute() const { return compute_; }
  const rt::Histogram& step_time() const { return step_; }
  /// From the tick's hand-off of its outputs to the output thread's first write of them [ns].
  const rt::Histogram& output_delay() const { return output_delay_; }
  rt::LogQueue& log() { return log_; }
  ControlPlane& control() { return *control_; }

 private:
  friend class ControlPlane;

  struct ProfileWindow {
    std::uint64_t end_tick = 0;
    std::uint32_t count = 0;
    // Per tick of the window [ns] / counts; phases in kudaku_SimProfile order.
    std::vector<std::int64_t> step, forces, solve, integrate, contact, plasticity, fragments,
        dds_in, dds_out, cg, pairs;
    bool ready = false;
    void resize(std::size_t n);
  };
  /// Times of one tick's phases [ns, CLOCK_MONOTONIC].
  struct TickTimes {
    std::int64_t start = 0, taken = 0, stepped = 0, written = 0;
  };
  /// Per tool, what the publisher reads for LoopStats (the tick stores, relaxed).
  struct SharedToolStats {
    std::atomic<std::uint32_t> tool_id{0};
    std::atomic<std::uint64_t> owner{0}, claims{0}, foreign{0}, rejected{0}, jumps{0},
        watchdog_trips{0}, releases{0};
  };
  /// The GUID of a tool's owner, resolved by the publisher, read by the tick (a seqlock).
  struct GuidSlot {
    std::atomic<std::uint32_t> seq{0};
    std::atomic<std::uint64_t> handle{0}, hi{0}, lo{0};
    void write(std::uint64_t h, const std::uint8_t (&guid)[16]) noexcept;
    bool read(std::uint64_t h, std::uint8_t (&out)[16]) const noexcept;
  };

  // The steps of one tick, in order (docs/architecture.md, "One tick").
  void apply_control_actions() noexcept;
  void take_commands() noexcept;
  void drive_tools() noexcept;
  void step_world() noexcept;
  void publish_inputs() noexcept;
  void write_feedback() noexcept;
  void write_status(std::int64_t wake_lateness_ns) noexcept;
  void hand_off_outputs() noexcept;
  void hand_off_snapshot() noexcept;
  void hand_off_world_snapshot() noexcept;
  void record_profile(const TickTimes& t, std::int64_t wake_lateness_ns) noexcept;

  bool holding() const noexcept;  // paused, faulted, or a scene swap pending
  bool try_swap() noexcept;       // the pending scene in, when every tool's output is at zero
  void ack(const ControlAction& a, PreparedScene* retired = nullptr) noexcept;

  /// What one tick writes: every tool's ToolFeedback and the SimStatus. The tick fills one and
  /// queues it for the output thread (server_outputs.cpp) in a SpscRing of kOutputQueue sets.
  struct TickOutputs {
    std::uint64_t seq = 0;    // 1, 2, ... in queue order
    std::int64_t handed_ns = 0;  // CLOCK_MONOTONIC when the tick handed it off
    std::uint32_t tools = 0;  // feedback[0, tools) are this tick's
    std::array<kudaku_ToolFeedback, CommandIntake::kMaxTools> feedback{};
    kudaku_SimStatus status{};
  };
  // The output thread (server_outputs.cpp): writes the tick's outputs with dds_write, so the tick
  // itself never calls into Cyclone's write path (its freelists, locks and sends).
  void start_outputs();
  void stop_output_thread();
  void output_main() noexcept;
  void write_outputs(TickOutputs& o) noexcept;
  /// With outputs_inline_: writes every queued set in the calling thread (run()'s, after a tick).
  void write_queued_outputs() noexcept;

  // The publisher thread (server_publisher.cpp).
  void worker_main() noexcept;
  void publish_snapshot(const Snapshot& s);
  void publish_surfaces(const Snapshot& s);
  void publish_profile(ProfileWindow& w);
  void publish_loop_stats();
  void resolve_owner_guids();
  void drain_logs();
  void publish_tool_inputs();  // the tick's ToolInput queue, written
  // The snapshot thread (server_publisher.cpp): WorldSnapshot from the tick's WorldCopy.
  void snapshot_main() noexcept;
  bool publish_world_snapshot();  // one hand-off, if there is one; true if there was
  /// Registers the feedback and tool-input instances of `ids` (any thread; before they are used).
  void register_tool_instances(const std::vector<std::uint32_t>& ids);

  config::ServerConfig config_;
  haptics::DeviceProfile profile_;
  std::unique_ptr<PreparedScene> current_;

  // DDS, in creation order (destroyed in reverse).
  CommandIntake intake_;
  dds::Topic<kudaku_ToolFeedback> fb_topic_;
  dds::Topic<kudaku_SimStatus> status_topic_;
  dds::Topic<kudaku_BodyState> state_topic_;
  dds::Topic<kudaku_SimProfile> profile_topic_;
  dds::Topic<kudaku_ToolInput> input_topic_;
  dds::Topic<kudaku_LoopStats> loop_stats_topic_;
  dds::Topic<kudaku_WorldSnapshot> world_snapshot_topic_;
  dds::Topic<kudaku_BodySurface> surface_topic_;
  dds::Writer<kudaku_ToolFeedback> fb_writer_;
  dds::Writer<kudaku_SimStatus> status_writer_;
  dds::Writer<kudaku_BodyState> state_writer_;
  dds::Writer<kudaku_SimProfile> profile_writer_;
  dds::Writer<kudaku_ToolInput> input_writer_;
  dds::Writer<kudaku_LoopStats> loop_stats_writer_;
  dds::Writer<kudaku_WorldSnapshot> world_snapshot_writer_;
  dds::Writer<kudaku_BodySurface> surface_writer_;
  std::uint32_t surface_bodies_ = 0;      // BodySurface instances written (publisher)
  std::uint32_t surface_generation_ = 0;  // their generation (publisher)

  kudaku_SimStatus status_{};
  std::uint32_t generation_ = 0;
  bool paused_ = false;
  bool faulted_ = false;         // the world's step threw: held until a reset or load
  bool stepped_ = false;         // this tick stepped the world
  bool swapped_ = false;         // this tick swapped a new scene in (and does not step it)
  ControlAction pending_swap_{};
  bool swap_pending_ = false;
  std::uint64_t swap_wait_ticks_ = 0;
  std::uint64_t loop_ticks_ = 0;
  std::uint64_t take_failures_ = 0;
  std::uint64_t overruns_ = 0;
  std::uint64_t skipped_slots_ = 0;
  std::uint64_t snapshot_busy_ = 0;
  std::uint64_t step_exceptions_ = 0;
  std::int64_t last_step_ns_ = 0;
  std::atomic<int> state_every_ticks_;
  // WorldSnapshot: a periodic one due (at a multiple of snapshot_every), and the control plane's
  // request being carried out (its action; id 0: none). The tick retries every tick until the
  // copy is handed off.
  bool world_snapshot_due_ = false;
  ControlAction world_snapshot_request_{};
  std::uint64_t world_snapshots_handed_off_ = 0;
  std::uint64_t world_snapshots_deferred_ = 0;
  std::atomic<std::uint64_t> shared_world_snapshots_deferred_{0};
  std::atomic<std::uint64_t> world_snapshots_written_{0};
  std::atomic<std::uint64_t> world_snapshot_write_failures_{0};
  rt::Histogram lateness_;
  rt::Histogram compute_;  // whole tick work [ns]
  rt::Histogram step_;     // world.step() only [ns]
  // What the publisher reads of the tick's counters for LoopStats (relaxed; written by the tick).
  std::atomic<std::uint64_t> shared_loop_ticks_{0};
  std::atomic<std::uint64_t> shared_world_tick_{0};
  std::atomic<std::uint64_t> shared_overruns_{0};
  std::atomic<std::uint64_t> shared_skipped_slots_{0};
  std::atomic<std::uint64_t> shared_snapshot_busy_{0};
  std::atomic<std::uint32_t> shared_generation_{0};
  std::atomic<std::uint32_t> shared_tool_count_{0};
  std::unique_ptr<std::array<SharedToolStats, CommandIntake::kMaxTools>> tool_stats_;
  std::unique_ptr<std::array<GuidSlot, CommandIntake::kMaxTools>> owner_guids_;
  // Per tool: an owner the publisher found no longer matched (its writer left).
  std::unique_ptr<std::array<std::atomic<std::uint64_t>, CommandIntake::kMaxTools>> owner_gone_;
  dds::Sample<kudaku_LoopStats> loop_stats_;  // publisher only

  // Hand-off to the publisher: try_lock from the tick (never waits), lock from the publisher.
  // It also guards current_ against a swap while the publisher reads the scene.
  std::mutex snapshot_mutex_;
  std::mutex profile_mutex_;
  // The WorldCopy hand-off: try_lock from the tick, lock from the snapshot thread (which holds it
  // to copy the state out, never while writing). Also guards current_ against a swap meanwhile.
  std::mutex world_snapshot_mutex_;
  ProfileWindow window_;        // filled by the tick
  ProfileWindow handoff_window_;
  ProfileWindow worker_window_;

  rt::LogQueue log_;
  std::unique_ptr<rt::SpscQueue<CommandLogRecord, 16384>> command_log_queue_;
  // ToolInput samples of the tick, written by the publisher (see publish_inputs).
  std::unique_ptr<rt::SpscQueue<kudaku_ToolInput, 4096>> input_queue_;
  std::atomic<std::FILE*> command_log_{nullptr};
  std::atomic<bool> command_log_active_{false};
  std::atomic<std::uint64_t> command_log_write_errors_{0};
  std::uint64_t command_log_reported_drops_ = 0;  // publisher only

  // Control plane <-> tick.
  std::unique_ptr<rt::SpscQueue<ControlAction, 64>> actions_;
  std::unique_ptr<rt::SpscQueue<ControlAck, 64>> acks_;
  std::atomic<bool> loading_{false};

  std::thread worker_;
  std::atomic<bool> worker_stop_{false};
  std::thread snapshot_thread_;
  std::atomic<bool> snapshot_stop_{false};
  std::unique_ptr<ControlPlane> control_;

  // Tick -> output thread.
  // kOutputQueue sets: the output thread may be up to that many ticks late before a set is
  // dropped (33 buffers with the spare, about 29 kB each with 256 tools' ToolFeedback).
  static constexpr std::size_t kOutputQueue = 32;
  std::unique_ptr<rt::SpscRing<TickOutputs, kOutputQueue>> outputs_;
  rt::Doorbell outputs_bell_;
  std::atomic<std::uint64_t> outputs_published_{0};      // tick: sets queued
  std::atomic<std::uint64_t> outputs_dropped_{0};        // tick: samples of sets dropped (queue full)
  std::atomic<std::uint64_t> outputs_written_seq_{0};    // output thread: seq of the last set written
  std::atomic<std::uint64_t> outputs_sets_written_{0};   // output thread
  std::atomic<std::uint64_t> output_write_failures_{0};  // output thread
  std::atomic<bool> output_stop_{false};
  bool outputs_inline_ = false;  // run(): the ticking thread writes the outputs (not real-time)
  rt::Histogram output_delay_;  // output thread: hand-off to write [ns]
  std::thread output_thread_;
};

}  // namespace kudaku::server
