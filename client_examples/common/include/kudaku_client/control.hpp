// The client side of the control topics (SimControlRequest / SimControlReply, docs/protocol.md,
// "Control"): one request at a time, answered by the server's reply with the same client_id and
// request_id. A request whose reply does not come is sent again with the same request_id; the
// server answers a repeat without carrying it out twice.
#pragma once

#include <functional>
#include <string>
#include <string_view>

#include "dds/kudaku_dds.hpp"

namespace kudaku::client {

struct ControlReply {
  bool ok = false;
  std::uint64_t effective_tick = 0;  ///< tick at which the command took effect
  std::uint32_t generation = 0;      ///< scene generation after it
  std::string message;
};

class ControlClient {
 public:
  /// `client_id` must be unique among the server's clients (e.g. "record-<host>-<pid>").
  ControlClient(const dds::Participant& participant, std::string client_id);

  /// True once a server's request reader and reply writer are matched.
  bool server_matched() const;

  /// Sends `command` and waits up to `timeout_s` for its reply, repeating the request every
  /// second. `idle` (if set) is called about every 20 ms while waiting, e.g. to keep recording.
  /// Throws std::runtime_error when no reply comes in time.
  ControlReply request(kudaku_ControlCommand command, std::string_view argument = {},
                       std::string_view value = {}, double timeout_s = 5.0,
                       const std::function<void()>& idle = {});

  const std::string& client_id() const noexcept { return client_id_; }

 private:
  std::string client_id_;
  std::uint64_t next_request_id_;
  dds::Topic<kudaku_SimControlRequest> req_topic_;
  dds::Topic<kudaku_SimControlReply> reply_topic_;
  dds::Writer<kudaku_SimControlRequest> writer_;
  dds::Reader<kudaku_SimControlReply> reader_;
};

/// "<prefix>-<host>-<pid>": a client id unique on this network.
std::string unique_client_id(std::string_view prefix);

}  // namespace kudaku::client
