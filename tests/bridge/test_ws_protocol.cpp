// The Foxglove WebSocket protocol pieces of kudaku-bridge (client_examples/bridge/ws_protocol.hpp)
// without a network: the Message Data frame's bytes, the JSON the bridge sends, and a client's
// subscribe/unsubscribe messages, valid and hostile, against the protocol's rules. The real
// client library (@foxglove/ws-protocol) talks to the running bridge in test_bridge_e2e.cpp.
#include "bridge/ws_protocol.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace kudaku::bridge {
namespace {

std::vector<Channel> channels() {
  std::vector<Channel> c(3);
  for (std::uint32_t i = 0; i < 3; ++i) {
    c[i].id = i + 1;
    c[i].topic = "t" + std::to_string(i);
  }
  return c;
}

TEST(WsProtocol, MessageDataFrameIsOpcodeSubscriptionTimePayloadLittleEndian) {
  const std::uint8_t payload[] = {0xaa, 0xbb, 0xcc};
  std::vector<std::uint8_t> f;
  message_data(0x04030201u, 0x0c0b0a0908070605ull, payload, sizeof payload, f);
  const std::vector<std::uint8_t> expect = {0x01, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07,
                                            0x08, 0x09, 0x0a, 0x0b, 0x0c, 0xaa, 0xbb, 0xcc};
  EXPECT_EQ(f, expect);
}

TEST(WsProtocol, ServerMessagesAreTheProtocolsJson) {
  const auto info = nlohmann::json::parse(server_info_json("kudaku-bridge", {{"k", "v"}}, "42"));
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["name"], "kudaku-bridge");
  EXPECT_TRUE(info["capabilities"].is_array() && info["capabilities"].empty());
  EXPECT_EQ(info["metadata"]["k"], "v");
  EXPECT_EQ(info["sessionId"], "42");

  Channel c;
  c.id = 3;
  c.topic = "kudaku/BodyState";
  c.encoding = "cdr";
  c.schema_name = "kudaku::BodyState";
  c.schema = "module kudaku { \"quoted\" };\n";
  c.schema_encoding = "omgidl";
  const auto adv = nlohmann::json::parse(advertise_json({c}));
  EXPECT_EQ(adv["op"], "advertise");
  ASSERT_EQ(adv["channels"].size(), 1u);
  EXPECT_EQ(adv["channels"][0]["id"], 3);
  EXPECT_EQ(adv["channels"][0]["schema"], c.schema);  // escaped and back
  EXPECT_EQ(adv["channels"][0]["schemaEncoding"], "omgidl");

  const auto st = nlohmann::json::parse(status_json(StatusLevel::kWarning, "slow", "d"));
  EXPECT_EQ(st["op"], "status");
  EXPECT_EQ(st["level"], 1);
  EXPECT_EQ(st["id"], "d");
  EXPECT_FALSE(nlohmann::json::parse(status_json(StatusLevel::kError, "x")).contains("id"));
}

TEST(WsProtocol, SubscribeAndUnsubscribe) {
  Subscriptions s;
  EXPECT_TRUE(s.apply(R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":1},
                        {"id":4294967295,"channelId":3}]})",
                      channels())
                  .empty());
  std::uint32_t sub = 99;
  ASSERT_TRUE(s.find(1, sub));
  EXPECT_EQ(sub, 0u);
  ASSERT_TRUE(s.find(3, sub));
  EXPECT_EQ(sub, 4294967295u);
  EXPECT_FALSE(s.find(2, sub));
  EXPECT_TRUE(s.apply(R"({"op":"unsubscribe","subscriptionIds":[0]})", channels()).empty());
  EXPECT_FALSE(s.find(1, sub));
  EXPECT_EQ(s.size(), 1u);
  // After unsubscribing, the id and the channel may be used again.
  EXPECT_TRUE(s.apply(R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":1}]})", channels())
                  .empty());
}

TEST(WsProtocol, HostileClientMessagesAreRefusedOneByOneAndChangeNothingElse) {
  Subscriptions s;
  ASSERT_TRUE(s.apply(R"({"op":"subscribe","subscriptions":[{"id":5,"channelId":2}]})", channels())
                  .empty());
  struct Case {
    const char* text;
    const char* reason;
  };
  const Case cases[] = {
      {"", "not JSON"},
      {"{\"op\":\"subscribe\"", "not JSON"},
      {"\"subscribe\"", "a JSON object"},
      {"{\"subscriptions\":[]}", "a JSON object"},
      {"{\"op\":null}", "a JSON object"},
      {"{\"op\":\"setParameters\",\"parameters\":[]}", "not supported"},
      {"{\"op\":\"subscribe\"}", "must be an array"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":6}]}", "is not {"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":6,\"channelId\":\"2\"}]}", "is not {"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":4294967296,\"channelId\":1}]}",
       "is not {"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":-3,\"channelId\":1}]}", "is not {"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":6,\"channelId\":0}]}", "no channel 0"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":5,\"channelId\":1}]}", "already in use"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":6,\"channelId\":2}]}",
       "already subscribed"},
      {"{\"op\":\"unsubscribe\",\"subscriptionIds\":7}", "must be an array"},
      {"{\"op\":\"unsubscribe\",\"subscriptionIds\":[7]}", "no subscription 7"},
      {"{\"op\":\"unsubscribe\",\"subscriptionIds\":[true]}", "not a subscription id"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[[[[[[[[[[[1]]]]]]]]]]]}", "nested deeper"},
  };
  for (const Case& c : cases) {
    const auto problems = s.apply(c.text, channels());
    ASSERT_EQ(problems.size(), 1u) << c.text;
    EXPECT_NE(problems[0].find(c.reason), std::string::npos) << c.text << ": " << problems[0];
    std::uint32_t sub = 0;
    EXPECT_TRUE(s.find(2, sub) && sub == 5) << "the valid subscription is kept: " << c.text;
    EXPECT_EQ(s.size(), 1u) << c.text;
  }
  // Mixed: the valid entries of a message are applied, each invalid one reported.
  const auto problems = s.apply(
      R"({"op":"subscribe","subscriptions":[{"id":8,"channelId":1},{"id":9,"channelId":77},
         {"id":10,"channelId":3}]})",
      channels());
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(s.size(), 3u);
  // A megabyte-deep nesting is refused without building it (no stack or memory exhaustion).
  const std::string deep = std::string(1 << 20, '[') + std::string(1 << 20, ']');
  EXPECT_EQ(s.apply(deep, channels()).size(), 1u);
}

}  // namespace
}  // namespace kudaku::bridge
