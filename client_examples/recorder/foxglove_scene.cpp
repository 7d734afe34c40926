#include "recorder/foxglove_scene.hpp"

#include <map>
#include <stdexcept>

namespace kudaku::recorder {

SceneChannels::SceneChannels(mcap::Writer& writer, foxglove::SceneOptions options)
    : writer_(writer), builder_(options) {
  if (const std::string bad = foxglove::validate(options); !bad.empty())
    throw std::runtime_error("derived scene channels: " + bad);
  const std::string_view idl = foxglove::foxglove_idl_text();
  const std::span<const uint8_t> idl_bytes(reinterpret_cast<const uint8_t*>(idl.data()),
                                           idl.size());
  std::map<std::string_view, uint16_t> schemas;
  for (std::size_t i = 0; i < foxglove::kSceneChannelCount; ++i) {
    const auto& info = foxglove::kSceneChannels[i];
    auto it = schemas.find(info.schema_name);
    if (it == schemas.end())
      it = schemas.emplace(info.schema_name, writer_.add_schema(info.schema_name, "omgidl",
                                                               idl_bytes))
               .first;
    channel_[i] = writer_.add_channel(it->second, info.topic, "cdr");
  }
}

void SceneChannels::on_sample(std::string_view topic, std::span<const uint8_t> cdr,
                              uint64_t log_time, int64_t source_time) {
  out_.clear();
  builder_.on_sample(topic, cdr, source_time, out_);
  for (const auto& m : out_) {
    const auto i = static_cast<std::size_t>(m.channel);
    writer_.write_message(channel_[i], ++sequence_[i], log_time, static_cast<uint64_t>(m.time_ns),
                          m.cdr);
  }
}

std::vector<SceneChannelStats> SceneChannels::stats() const {
  std::vector<SceneChannelStats> out;
  for (std::size_t i = 0; i < foxglove::kSceneChannelCount; ++i)
    out.push_back({foxglove::kSceneChannels[i].topic,
                   std::string(foxglove::kSceneChannels[i].schema_name),
                   builder_.stats().messages[i], builder_.stats().bytes[i]});
  return out;
}

}  // namespace kudaku::recorder
