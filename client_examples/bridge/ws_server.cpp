#include "bridge/ws_server.hpp"

// websocketpp with standalone asio (Debian: libwebsocketpp-dev, libasio-dev).
#define ASIO_STANDALONE
#define _WEBSOCKETPP_CPP11_STL_
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include <algorithm>
#include <map>
#include <stdexcept>
#include <thread>
#include <vector>

namespace kudaku::bridge {

namespace {
using Server = websocketpp::server<websocketpp::config::asio>;
using Handle = websocketpp::connection_hdl;
}  // namespace

struct WsServer::Impl {
  Options options;
  Handlers handlers;
  Server server;
  std::map<Handle, std::uint64_t, std::owner_less<Handle>> ids;
  std::map<std::uint64_t, Server::connection_ptr> connections;
  std::uint64_t next_id = 1;
  std::uint16_t port = 0;
  std::thread thread;
  bool started = false, stopped = false;
  mutable std::mutex failure_mutex;
  std::string failure;

  bool validate(Handle h) {
    websocketpp::lib::error_code ec;
    Server::connection_ptr con = server.get_con_from_hdl(h, ec);
    if (ec) return false;
    if (static_cast<int>(connections.size()) >= options.max_connections) {
      con->set_status(websocketpp::http::status_code::service_unavailable,
                      std::to_string(options.max_connections) + " clients are connected already");
      return false;
    }
    if (!options.subprotocol.empty()) {
      const auto& wanted = con->get_requested_subprotocols();
      if (std::find(wanted.begin(), wanted.end(), options.subprotocol) == wanted.end()) {
        con->set_status(websocketpp::http::status_code::bad_request,
                        "request the WebSocket subprotocol " + options.subprotocol);
        return false;
      }
      con->select_subprotocol(options.subprotocol, ec);
    }
    return !ec;
  }

  void open(Handle h) {
    websocketpp::lib::error_code ec;
    Server::connection_ptr con = server.get_con_from_hdl(h, ec);
    if (ec) return;
    const std::uint64_t id = next_id++;
    ids[h] = id;
    connections[id] = con;
    const auto ep = con->get_raw_socket().remote_endpoint(ec);
    const std::string remote =
        ec ? std::string("?") : ep.address().to_string() + ":" + std::to_string(ep.port());
    if (handlers.open) handlers.open(id, remote);
  }

  void close(Handle h) {
    const auto it = ids.find(h);
    if (it == ids.end()) return;
    const std::uint64_t id = it->second;
    ids.erase(it);
    connections.erase(id);
    if (handlers.close) handlers.close(id);
  }

  void message(Handle h, Server::message_ptr msg) {
    const auto it = ids.find(h);
    if (it == ids.end() || !handlers.message) return;
    handlers.message(it->second, msg->get_payload(),
                     msg->get_opcode() != websocketpp::frame::opcode::text);
  }
};

WsServer::WsServer(Options options, Handlers handlers) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.options = std::move(options);
  m.handlers = std::move(handlers);
  // Quiet: what matters comes back through the handlers and the error codes.
  m.server.clear_access_channels(websocketpp::log::alevel::all);
  m.server.clear_error_channels(websocketpp::log::elevel::all);
  m.server.init_asio();
  m.server.set_reuse_addr(true);
  m.server.set_max_message_size(m.options.max_message_bytes);
  m.server.set_validate_handler([&m](Handle h) { return m.validate(h); });
  m.server.set_open_handler([&m](Handle h) { m.open(h); });
  m.server.set_close_handler([&m](Handle h) { m.close(h); });
  m.server.set_fail_handler([](Handle) {});
  m.server.set_message_handler([&m](Handle h, Server::message_ptr msg) { m.message(h, msg); });

  asio::error_code ec;
  const auto address = asio::ip::make_address(m.options.address, ec);
  if (ec) throw std::runtime_error("address " + m.options.address + ": " + ec.message());
  const std::string where = m.options.address + ":" + std::to_string(m.options.port);
  websocketpp::lib::error_code wec;
  m.server.listen(asio::ip::tcp::endpoint(address, m.options.port), wec);
  if (wec) throw std::runtime_error("cannot listen on " + where + ": " + wec.message());
  m.server.start_accept(wec);
  if (wec) throw std::runtime_error("cannot accept on " + where + ": " + wec.message());
  const auto local = m.server.get_local_endpoint(ec);
  m.port = ec ? m.options.port : local.port();
}

WsServer::~WsServer() { stop(); }

std::uint16_t WsServer::port() const noexcept { return impl_->port; }

void WsServer::start() {
  Impl& m = *impl_;
  if (m.started) return;
  m.started = true;
  m.thread = std::thread([&m] {
    // A handler's exception ends the loop; failure() tells the owner.
    try {
      m.server.run();
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(m.failure_mutex);
      m.failure = std::string("network thread: ") + e.what();
    } catch (...) {
      std::lock_guard<std::mutex> lock(m.failure_mutex);
      m.failure = "network thread: unknown exception";
    }
  });
}

void WsServer::post(std::function<void()> work) {
  asio::post(impl_->server.get_io_service(), std::move(work));
}

bool WsServer::send(std::uint64_t id, const void* data, std::size_t size, bool binary) {
  const auto it = impl_->connections.find(id);
  if (it == impl_->connections.end()) return false;
  const auto op = binary ? websocketpp::frame::opcode::binary : websocketpp::frame::opcode::text;
  return !it->second->send(data, size, op);
}

std::size_t WsServer::buffered_bytes(std::uint64_t id) const {
  const auto it = impl_->connections.find(id);
  return it == impl_->connections.end() ? 0 : it->second->get_buffered_amount();
}

void WsServer::close_all(const std::string& reason) {
  websocketpp::lib::error_code ec;
  impl_->server.stop_listening(ec);
  for (auto& [id, con] : impl_->connections)
    con->close(websocketpp::close::status::going_away, reason, ec);
}

std::size_t WsServer::connections() const { return impl_->connections.size(); }

std::string WsServer::failure() const {
  std::lock_guard<std::mutex> lock(impl_->failure_mutex);
  return impl_->failure;
}

void WsServer::stop() {
  Impl& m = *impl_;
  if (m.stopped) return;
  m.stopped = true;
  m.server.stop();
  if (m.thread.joinable()) m.thread.join();
}

}  // namespace kudaku::bridge
