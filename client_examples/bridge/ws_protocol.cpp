#include "bridge/ws_protocol.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>

namespace kudaku::bridge {

using nlohmann::json;

std::string server_info_json(std::string_view name,
                             const std::map<std::string, std::string>& metadata,
                             std::string_view session_id) {
  json j = {{"op", "serverInfo"},
            {"name", name},
            {"capabilities", json::array()},
            {"metadata", metadata},
            {"sessionId", session_id}};
  return j.dump();
}

std::string advertise_json(const std::vector<Channel>& channels) {
  json list = json::array();
  for (const auto& c : channels)
    list.push_back({{"id", c.id},
                    {"topic", c.topic},
                    {"encoding", c.encoding},
                    {"schemaName", c.schema_name},
                    {"schema", c.schema},
                    {"schemaEncoding", c.schema_encoding}});
  return json{{"op", "advertise"}, {"channels", std::move(list)}}.dump();
}

std::string status_json(StatusLevel level, std::string_view message, std::string_view id) {
  json j = {{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}};
  if (!id.empty()) j["id"] = id;
  return j.dump();
}

void message_data(std::uint32_t subscription_id, std::uint64_t log_time_ns,
                  const std::uint8_t* payload, std::size_t size, std::vector<std::uint8_t>& out) {
  out.resize(13 + size);
  out[0] = 0x01;
  for (int i = 0; i < 4; ++i) out[1 + i] = static_cast<std::uint8_t>(subscription_id >> (8 * i));
  for (int i = 0; i < 8; ++i) out[5 + i] = static_cast<std::uint8_t>(log_time_ns >> (8 * i));
  std::copy(payload, payload + size, out.begin() + 13);
}

namespace {

// A JSON number that is an integer in 0..2^32-1.
bool as_u32(const json& v, std::uint32_t& out) {
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    if (u > 0xffffffffULL) return false;
    out = static_cast<std::uint32_t>(u);
    return true;
  }
  if (v.is_number_integer()) {
    const auto i = v.get<std::int64_t>();
    if (i < 0 || i > 0xffffffffLL) return false;
    out = static_cast<std::uint32_t>(i);
    return true;
  }
  return false;
}

std::string shorten(std::string_view s) {
  return s.size() <= 80 ? std::string(s) : std::string(s.substr(0, 77)) + "...";
}

}  // namespace

std::vector<std::string> Subscriptions::apply(std::string_view text,
                                              const std::vector<Channel>& channels) {
  std::vector<std::string> problems;
  // Values nested deeper than any protocol message are not built (a hostile client's deeply
  // nested text must not exhaust the stack or memory), and the message is refused.
  constexpr int kMaxDepth = 8;
  bool too_deep = false;
  const json j = json::parse(
      text,
      [&](int depth, json::parse_event_t, json&) {
        if (depth <= kMaxDepth) return true;
        too_deep = true;
        return false;
      },
      /*allow_exceptions=*/false);
  if (too_deep) return {"nested deeper than " + std::to_string(kMaxDepth) + " levels"};
  if (j.is_discarded()) return {"not JSON: " + shorten(text)};
  if (!j.is_object() || !j.contains("op") || !j["op"].is_string())
    return {"not a protocol message (a JSON object with a string \"op\"): " + shorten(text)};
  const std::string op = j["op"].get<std::string>();

  if (op == "subscribe") {
    if (!j.contains("subscriptions") || !j["subscriptions"].is_array())
      return {"subscribe: \"subscriptions\" must be an array"};
    for (const json& s : j["subscriptions"]) {
      std::uint32_t id = 0, channel = 0;
      if (!s.is_object() || !s.contains("id") || !s.contains("channelId") ||
          !as_u32(s["id"], id) || !as_u32(s["channelId"], channel)) {
        problems.push_back("subscribe: " + shorten(s.dump()) +
                           " is not {\"id\": 0..4294967295, \"channelId\": 0..4294967295}");
        continue;
      }
      const bool known = std::any_of(channels.begin(), channels.end(),
                                     [&](const Channel& c) { return c.id == channel; });
      if (!known) {
        problems.push_back("subscribe: no channel " + std::to_string(channel) +
                           " (subscription " + std::to_string(id) + ")");
        continue;
      }
      if (by_id_.count(id) != 0) {
        problems.push_back("subscribe: subscription id " + std::to_string(id) +
                           " is already in use");
        continue;
      }
      if (by_channel_.count(channel) != 0) {
        problems.push_back("subscribe: channel " + std::to_string(channel) +
                           " is already subscribed as " + std::to_string(by_channel_[channel]));
        continue;
      }
      by_id_[id] = channel;
      by_channel_[channel] = id;
    }
    return problems;
  }

  if (op == "unsubscribe") {
    if (!j.contains("subscriptionIds") || !j["subscriptionIds"].is_array())
      return {"unsubscribe: \"subscriptionIds\" must be an array"};
    for (const json& v : j["subscriptionIds"]) {
      std::uint32_t id = 0;
      if (!as_u32(v, id)) {
        problems.push_back("unsubscribe: " + shorten(v.dump()) + " is not a subscription id");
        continue;
      }
      const auto it = by_id_.find(id);
      if (it == by_id_.end()) {
        problems.push_back("unsubscribe: no subscription " + std::to_string(id));
        continue;
      }
      by_channel_.erase(it->second);
      by_id_.erase(it);
    }
    return problems;
  }

  return {"op \"" + shorten(op) +
          "\" is not supported: kudaku-bridge offers subscribe and unsubscribe only (no "
          "capabilities)"};
}

bool Subscriptions::find(std::uint32_t channel, std::uint32_t& subscription) const {
  const auto it = by_channel_.find(channel);
  if (it == by_channel_.end()) return false;
  subscription = it->second;
  return true;
}

}  // namespace kudaku::bridge
