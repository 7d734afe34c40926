// The server's control plane: SimControlRequest in, SimControlReply out, and the scene's
// topology and SceneInfo, on a thread of its own (never the tick's). docs/protocol.md,
// "SimControlRequest / SimControlReply"; docs/safety.md, "The control plane".
//
// - Per period it takes at most control.max_requests_per_tick requests; the rest wait in the
//   reader, whose resource limits bound them (control.max_clients instances of 32 samples).
// - PAUSE, RESUME and SNAPSHOT are actions for the tick (ServerLoop's action queue); the reply is
//   written when the tick has carried them out, with the tick they took effect at (SNAPSHOT: the
//   tick whose state the WorldSnapshot holds). One SNAPSHOT is in flight at a time; requests
//   that come meanwhile are answered with it.
// - LOAD_SCENE names a scene in the allowlisted scenes directory (SceneCatalog): it is read,
//   checked, parsed, estimated against the budget and built on a loader thread; the built scene
//   is handed to the tick, which swaps it in between two ticks. RESET rebuilds the current scene
//   the same way. One load at a time; another request for one meanwhile is refused ("busy").
// - A client's requests are carried out and answered in the order it sent them (a request that
//   arrives while one of the same client is pending waits behind it).
// - A repeated (client_id, request_id) is answered again without running twice; the client
//   table is bounded (control.max_clients, least recently used evicted).
// - Every exception is caught here and becomes a refusal; reliable writes may wait (at most
//   kReplyMaxBlocking) but only this thread waits.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "app/scene_catalog.hpp"
#include "app/scene_loading.hpp"
#include "config/server_config.hpp"
#include "dds/kudaku_dds.hpp"

namespace kudaku::server {

class ServerLoop;
struct ControlAck;

class ControlPlane {
 public:
  /// Longest a reply, topology or SceneInfo write may wait for a slow reader.
  static constexpr dds_duration_t kReplyMaxBlocking = DDS_MSECS(20);

  ControlPlane(ServerLoop& loop, const dds::Participant& participant,
               const config::ServerConfig& config, const haptics::DeviceProfile& profile);
  ~ControlPlane();
  ControlPlane(const ControlPlane&) = delete;
  ControlPlane& operator=(const ControlPlane&) = delete;

  void start();
  /// Stops the thread within a period. A scene still being built is abandoned (its thread runs
  /// on, detached, until the World's constructor returns; nothing waits for it).
  void stop();

  /// One pass (what the thread does every period).
  void poll();

  /// Writes the topology of every body and the SceneInfo of `scene` (reliable,
  /// transient-local), disposing bodies of an earlier, larger scene.
  void publish_scene(const LoadedScene& scene, const core::World& world, std::uint32_t generation);

  struct Counters {
    std::uint64_t requests = 0;           ///< requests taken
    std::uint64_t refused_busy = 0;       ///< refused for the plane's own limits
    std::uint64_t clients_evicted = 0;
    std::uint64_t samples_rejected = 0;   ///< refused by the reader's resource limits
    std::uint64_t write_failures = 0;     ///< reply / topology / SceneInfo writes that failed
  };
  /// Thread-safe (the publisher reads it for LoopStats).
  Counters counters();

  /// The per-mass step cost the budget uses [ns] (measured at start when not configured).
  double step_ns_per_mass() const { return step_ns_per_mass_; }
  /// Whether LOAD_SCENE can be used: the scenes directory exists.
  bool has_catalog() const { return catalog_.has_value(); }

 private:
  struct ClientRecord {
    std::string client_id;
    std::uint64_t request_id = 0;
    bool ok = false;
    std::uint64_t effective_tick = 0;
    std::uint32_t generation = 0;
    std::string message;
    std::uint64_t last_used = 0;
  };
  struct Pending {            // a request waiting for the tick's acknowledgement or a load
    std::uint64_t action_id = 0;  // 0: a load still being built
    kudaku_SimControlRequest request{};
    std::string done_message;  // the reply's message once acknowledged
    int copies = 1;            // retries that arrived meanwhile are answered too
    bool snapshot = false;     // a CONTROL_SNAPSHOT (several may share one action)
  };
  struct LoadJob;             // a scene being built on the loader thread

  void handle(const kudaku_SimControlRequest& req);
  void dispatch(const kudaku_SimControlRequest& req);
  bool busy(const std::string& client) const;  // a request of `client` is pending or deferred
  void run_deferred();
  void reply(const kudaku_SimControlRequest& req, bool ok, const std::string& message,
             std::uint64_t effective_tick, std::uint32_t generation, bool remember = true);
  ClientRecord* find_client(const std::string& id);
  ClientRecord& remember_client(const std::string& id);
  bool post(std::uint64_t id, int kind, PreparedScene* scene);
  void start_load(const kudaku_SimControlRequest& req, bool reset);
  void finish_load();
  void on_ack(const ControlAck& a);
  void run();

  ServerLoop& loop_;
  config::ServerConfig config_;
  haptics::DeviceProfile profile_;
  std::optional<SceneCatalog> catalog_;
  std::string catalog_error_;
  double step_ns_per_mass_ = 0;
  LoadedScene current_scene_;  // what RESET rebuilds

  dds::Topic<kudaku_SimControlRequest> req_topic_;
  dds::Topic<kudaku_SimControlReply> reply_topic_;
  dds::Topic<kudaku_BodyTopology> topo_topic_;
  dds::Topic<kudaku_SceneInfo> scene_topic_;
  dds::Entity req_reader_;
  dds::Writer<kudaku_SimControlReply> reply_writer_;
  dds::Writer<kudaku_BodyTopology> topo_writer_;
  dds::Writer<kudaku_SceneInfo> scene_writer_;
  std::uint32_t published_bodies_ = 0;

  std::vector<ClientRecord> clients_;
  std::uint64_t use_counter_ = 0;
  std::vector<Pending> pending_;
  // Requests of a client that has one pending, in arrival order: a client's requests are
  // carried out and answered in the order it sent them. Bounded (kMaxDeferred).
  static constexpr std::size_t kMaxDeferred = 256;
  std::vector<kudaku_SimControlRequest> deferred_;
  std::uint64_t next_action_id_ = 0;
  std::shared_ptr<LoadJob> job_;
  std::thread loader_;

  std::mutex counters_mutex_;
  Counters counters_;

  std::thread thread_;
  std::atomic<bool> stop_{false};
};

}  // namespace kudaku::server
