// kudaku-bridge: kudaku's DDS topics and the derived scene channels, live, over the Foxglove
// WebSocket protocol (docs/foxglove.md, "Live").
//
// Two threads. The DDS thread (the one calling poll()) waits on a waitset over one reader per
// topic, takes the serialized samples (dds_takecdr, as kudaku-record does), feeds the scene
// builder, and hands everything subscribed to the network thread in one batch per poll. The
// network thread (asio, websocketpp) owns the connections and writes each message to every
// connection subscribed to its channel.
//
// A topic's DDS reader exists only while a client needs it (subscribed to it, or to a derived
// channel made from it; closed 3 s after the last one leaves): every reader costs the server a
// send per write, so an idle bridge costs it nothing but the latched topics (BodyTopology,
// SceneInfo: read always, kept per instance and sent to each new subscriber first).
//
// A slow client never slows anything else: the bridge is one more DDS subscriber (best-effort
// readers for the streams; the server's writers do not wait for it), the DDS thread never waits
// for the network thread (a batch that would exceed `backlog_bytes` of work not yet handled is
// dropped and counted), and a connection whose unsent bytes exceed `client_buffer_bytes` loses
// messages (counted, with a warning status to it at most once a second) while the others go on.
#pragma once

#include "bridge/ws_protocol.hpp"
#include "foxglove/scene_builder.hpp"

#include <dds/dds.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace kudaku::bridge {

struct BridgeOptions {
  std::string address = "127.0.0.1";  ///< listen address; loopback unless told otherwise
  std::uint16_t port = 8765;          ///< 0: any free port (see Bridge::port())
  std::vector<std::string> topics;    ///< native topics to serve, globs as kudaku-record's
  bool scene = true;                  ///< serve the derived scene channels
  foxglove::SceneOptions scene_options;
  std::size_t client_buffer_bytes = 8u << 20;  ///< per connection, unsent, before dropping
  std::size_t backlog_bytes = 64u << 20;       ///< handed to the network thread, not yet sent
  int max_clients = 16;
};

/// Checks BridgeOptions; "" or what is wrong (option, value, allowed range).
std::string validate(const BridgeOptions& o);

struct ClientStats {
  std::uint64_t id = 0;         ///< 1, 2, ... in order of connection
  std::string remote;           ///< address:port of the client
  bool connected = false;
  double connected_s = 0;       ///< how long it was (or has been) connected
  std::size_t subscriptions = 0;
  std::uint64_t messages = 0;   ///< Message Data frames sent
  std::uint64_t bytes = 0;      ///< their payload bytes
  std::uint64_t dropped = 0;    ///< frames not sent: the connection's buffer was full
  std::uint64_t refused = 0;    ///< client messages answered with an error status
};

struct TopicStats {
  std::string topic;
  std::uint64_t taken = 0;      ///< samples taken from DDS (or derived, for foxglove/*)
  std::uint64_t thinned = 0;    ///< left out by the scene rate (BodyState only)
  std::uint64_t lost = 0;       ///< DDS sample-lost status
  std::uint32_t matched_writers = 0;
};

struct BridgeStats {
  std::vector<TopicStats> topics;
  std::vector<ClientStats> clients;
  std::uint64_t backlog_dropped = 0;  ///< messages dropped because the network thread lagged
  foxglove::SceneStats scene;
};

class Bridge {
 public:
  /// Creates the readers and starts listening (throws std::runtime_error: DDS errors, the
  /// address cannot be bound, no topic selected).
  Bridge(dds_entity_t participant, BridgeOptions options);
  ~Bridge();
  Bridge(const Bridge&) = delete;
  Bridge& operator=(const Bridge&) = delete;

  /// The port it listens on.
  std::uint16_t port() const noexcept;
  /// The advertised channels (native first, then derived).
  const std::vector<Channel>& channels() const noexcept;

  /// Waits up to `timeout` for samples, takes them all and hands them to the network thread.
  /// One thread calls it in a loop.
  void poll(dds_duration_t timeout);

  /// A copy of the counts (the thread that calls poll()).
  BridgeStats stats();

  /// Closes every connection and stops the network thread. Idempotent; the destructor calls it.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace kudaku::bridge
