// A small WebSocket server on one network thread (websocketpp on standalone asio), behind an
// interface of plain types. websocketpp 0.8 does not compile as C++20, so ws_server.cpp is
// built as C++17 in a library of its own and nothing else includes websocketpp.
//
// Connections are named by ids (1, 2, ...). The handlers and every call marked "network thread"
// run on the server's thread; post() hands work to it from any thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

namespace kudaku::bridge {

class WsServer {
 public:
  struct Options {
    std::string address = "127.0.0.1";
    std::uint16_t port = 0;               ///< 0: any free port
    std::string subprotocol;              ///< a client must request it; it is selected
    int max_connections = 16;             ///< more are refused (HTTP 503)
    std::size_t max_message_bytes = 65536;  ///< larger client messages close the connection
  };
  struct Handlers {
    std::function<void(std::uint64_t id, const std::string& remote)> open;
    std::function<void(std::uint64_t id)> close;
    std::function<void(std::uint64_t id, const std::string& payload, bool binary)> message;
  };

  /// Binds and listens (throws std::runtime_error with the address on failure); the thread
  /// starts with start().
  WsServer(Options options, Handlers handlers);
  ~WsServer();
  WsServer(const WsServer&) = delete;
  WsServer& operator=(const WsServer&) = delete;

  std::uint16_t port() const noexcept;
  void start();
  /// Runs `work` on the network thread (any thread).
  void post(std::function<void()> work);

  /// Network thread: queues a message; false if the connection is gone or failing.
  bool send(std::uint64_t id, const void* data, std::size_t size, bool binary);
  /// Network thread: bytes queued for the connection and not yet written to its socket.
  std::size_t buffered_bytes(std::uint64_t id) const;
  /// Network thread: stops accepting and starts closing every connection (going away).
  void close_all(const std::string& reason);
  /// Connections open now (network thread).
  std::size_t connections() const;

  /// Stops the loop and joins the thread (any thread but the network thread). Idempotent.
  void stop();
  /// Set when the network thread ended on an exception (the message), "" otherwise (any thread).
  std::string failure() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace kudaku::bridge
