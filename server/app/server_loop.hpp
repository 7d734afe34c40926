// The live server's loop object: one World, its DDS endpoints, the safety layer of each tool,
// and a non-real-time worker thread. Built in the init phase (everything allocated there); then
// tick() is the run phase's unit of work, callable tick by tick from a test without any clock,
// and run() drives it from the absolute-deadline clock (docs/server.md, docs/architecture.md).
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "config/server_config.hpp"
#include "core/world.hpp"
#include "dds/kudaku_dds.hpp"
#include "haptics/command_validator.hpp"
#include "haptics/device_profile.hpp"
#include "haptics/output_shaper.hpp"
#include "rt/histogram.hpp"
#include "rt/log_queue.hpp"
#include "rt/spsc_queue.hpp"

namespace kudaku::server {

/// A scene as the server loads it: the file, the overrides applied to it (the device profile's
/// coupling first, then the user's), and the result.
struct LoadedScene {
  std::string path;
  std::string yaml;  ///< the file's text as read (published in SceneInfo)
  std::vector<std::string> overrides;
  core::SceneDesc desc;
};

/// Loads `path` with `user_overrides`, giving every tool body the profile's coupling stiffness
/// and damping (as "bodies.<name>.tool.stiffness=..." overrides, so the offline runner can
/// rebuild exactly the same scene). Throws config::ConfigError.
LoadedScene load_scene_for_device(const std::string& path,
                                  const std::vector<std::string>& user_overrides,
                                  const haptics::DeviceProfile& profile);

/// The profile named in `device`, with its explicit overrides applied.
haptics::DeviceProfile make_profile(const config::DeviceConfig& device);

/// One line of the command log: the pose the world was commanded with before stepping `tick`.
struct CommandLogRecord {
  std::uint64_t tick;
  std::uint32_t tool;  ///< index into model().tools
  std::uint8_t engaged;
  double position[3];
  double orientation[4];
};

class ServerLoop {
 public:
  ServerLoop(const config::ServerConfig& config, const haptics::DeviceProfile& profile,
             LoadedScene scene, const dds::Participant& participant);
  ~ServerLoop();
  ServerLoop(const ServerLoop&) = delete;
  ServerLoop& operator=(const ServerLoop&) = delete;

  /// Writes a per-tick command log to `file` (kept open by the caller), with its header. From the
  /// next tick on; stops at a reset or scene load (the log then describes generation 0 only).
  void open_command_log(std::FILE* file);

  /// Starts / stops the worker thread (logging, command log, BodyState and SimProfile writes).
  void start_worker();
  void stop_worker();

  /// The run-phase tick: take commands, validate, step, shape, write feedback and status, hand
  /// state and profile to the worker. Never allocates, blocks or throws.
  void tick(std::int64_t wake_lateness_ns) noexcept;

  /// Between ticks: takes control requests and carries them out (may allocate and block).
  void service_control();

  /// The clock loop: tick at t0 + k * period until `stop` or `max_ticks` loop ticks (0: no
  /// limit). Overruns are counted and skipped, never burst.
  void run(const std::atomic<bool>& stop, std::uint64_t max_ticks = 0);

  /// Writes the topology of every body (reliable, transient-local). Not on the tick.
  void publish_topology();

  /// Writes one SimStatus with RUN_STATE_STOPPING.
  void announce_stopping();

  /// What the loop has measured, for the shutdown summary.
  std::string summary() const;

  const core::World& world() const { return *world_; }
  std::uint64_t loop_ticks() const { return loop_ticks_; }
  std::uint64_t rejected_commands() const;
  std::uint64_t watchdog_events() const;
  std::uint64_t write_failures() const { return write_failures_; }
  std::uint32_t generation() const { return generation_; }
  bool paused() const { return paused_; }
  const rt::Histogram& lateness() const { return lateness_; }
  const rt::Histogram& compute() const { return compute_; }
  const rt::Histogram& step_time() const { return step_; }
  rt::LogQueue& log() { return log_; }

 private:
  struct ToolChannel {
    core::Index tool = 0;          // index into model().tools
    std::uint32_t tool_id = 0;     // body index = ToolCommand.tool_id
    haptics::CommandValidator validator;
    haptics::OutputShaper shaper;
    bool has_command = false;
    bool engaged = false;
    bool rejected_last = false;
    std::uint64_t applied_seq = 0;
    std::int64_t applied_client_time_ns = 0;
    std::uint64_t last_valid_loop_tick = 0;
  };
  struct Snapshot {
    std::uint64_t tick = 0;
    std::uint32_t generation = 0;
    std::vector<core::Vec3> positions;
    std::vector<std::uint8_t> spring_state;
    std::vector<std::uint32_t> fragments;  // per body
    std::vector<std::uint8_t> outcome;     // per body
    bool ready = false;
  };
  struct ProfileWindow {
    std::uint64_t end_tick = 0;
    std::uint32_t count = 0;
    // Per tick of the window [ns] / counts; phases in kudaku_SimProfile order.
    std::vector<std::int64_t> step, forces, solve, integrate, contact, plasticity, fragments,
        dds_in, dds_out, cg, pairs;
    bool ready = false;
    void resize(std::size_t n);
  };

  void build(LoadedScene scene);  // World, tool channels, buffers (init phase or between ticks)
  void take_commands() noexcept;
  void worker_main();
  void publish_snapshot(const Snapshot& s);
  void publish_profile(const ProfileWindow& w);
  void publish_scene_info();  // SceneInfo of the current scene and generation (not on the tick)
  void publish_loop_stats();  // LoopStats from the histograms (worker, 1 Hz)
  void drain_logs();
  void handle_request(const kudaku_SimControlRequest& req);  // one request of service_control()
  void write_reply(const kudaku_SimControlRequest& req, bool ok, const std::string& message,
                   bool remember = true);

  config::ServerConfig config_;
  haptics::DeviceProfile profile_;
  LoadedScene scene_;
  std::unique_ptr<core::World> world_;
  std::vector<ToolChannel> tools_;
  std::vector<std::int32_t> channel_of_body_;  // body -> index into tools_, or -1

  // DDS, in creation order (destroyed in reverse).
  dds::Topic<kudaku_ToolCommand> cmd_topic_;
  dds::Topic<kudaku_ToolFeedback> fb_topic_;
  dds::Topic<kudaku_SimStatus> status_topic_;
  dds::Topic<kudaku_BodyTopology> topo_topic_;
  dds::Topic<kudaku_BodyState> state_topic_;
  dds::Topic<kudaku_SimProfile> profile_topic_;
  dds::Topic<kudaku_SimControlRequest> req_topic_;
  dds::Topic<kudaku_SimControlReply> reply_topic_;
  dds::Topic<kudaku_SceneInfo> scene_topic_;
  dds::Topic<kudaku_ToolInput> input_topic_;
  dds::Topic<kudaku_LoopStats> loop_stats_topic_;
  dds::Reader<kudaku_ToolCommand> cmd_reader_;
  dds::Writer<kudaku_ToolFeedback> fb_writer_;
  dds::Writer<kudaku_SimStatus> status_writer_;
  dds::Writer<kudaku_BodyTopology> topo_writer_;
  dds::Writer<kudaku_BodyState> state_writer_;
  dds::Writer<kudaku_SimProfile> profile_writer_;
  dds::Reader<kudaku_SimControlRequest> req_reader_;
  dds::Writer<kudaku_SimControlReply> reply_writer_;
  dds::Writer<kudaku_SceneInfo> scene_writer_;
  dds::Writer<kudaku_ToolInput> input_writer_;
  dds::Writer<kudaku_LoopStats> loop_stats_writer_;

  kudaku_ToolFeedback feedback_{};
  kudaku_SimStatus status_{};
  kudaku_ToolInput input_{};
  std::uint32_t generation_ = 0;
  std::uint32_t published_bodies_ = 0;
  bool paused_ = false;
  std::uint64_t loop_ticks_ = 0;
  std::uint64_t unknown_tool_commands_ = 0;
  std::uint64_t write_failures_ = 0;
  std::uint64_t take_failures_ = 0;
  std::uint64_t overruns_ = 0;
  std::uint64_t skipped_slots_ = 0;
  std::uint64_t snapshot_busy_ = 0;
  std::uint64_t watchdog_logged_ = 0;
  std::int64_t last_step_ns_ = 0;
  rt::Histogram lateness_;
  rt::Histogram compute_;  // whole tick work [ns]
  rt::Histogram step_;     // world.step() only [ns]
  // What the worker reads of the tick's counters for LoopStats (relaxed; written by the tick).
  std::atomic<std::uint64_t> shared_loop_ticks_{0};
  std::atomic<std::uint64_t> shared_world_tick_{0};
  std::atomic<std::uint64_t> shared_overruns_{0};
  std::atomic<std::uint64_t> shared_skipped_slots_{0};
  std::atomic<std::uint32_t> shared_generation_{0};
  dds::Sample<kudaku_LoopStats> loop_stats_;  // worker only

  // Hand-off to the worker: try_lock from the tick (never waits), lock from the worker.
  std::mutex snapshot_mutex_;
  Snapshot snapshot_;       // written by the tick
  Snapshot worker_snapshot_;  // the worker's copy
  std::mutex profile_mutex_;
  ProfileWindow window_;        // filled by the tick
  ProfileWindow handoff_window_;
  ProfileWindow worker_window_;

  rt::LogQueue log_;
  std::unique_ptr<rt::SpscQueue<CommandLogRecord, 16384>> command_log_queue_;
  std::atomic<std::FILE*> command_log_{nullptr};
  std::atomic<bool> command_log_active_{false};

  std::thread worker_;
  std::atomic<bool> worker_stop_{false};
  // BodyState samples, one per body (worker only).
  std::vector<dds::Sample<kudaku_BodyState>> state_samples_;

  // Control: the last request and reply of each client (duplicates are answered again).
  struct ClientRecord {
    std::uint64_t request_id = 0;
    bool ok = false;
    std::uint64_t effective_tick = 0;
    std::uint32_t generation = 0;
    std::string message;
  };
  std::map<std::string, ClientRecord> clients_;
};

}  // namespace kudaku::server
