// The derived scene channels of a recording (docs/foxglove.md): every recorded sample also goes
// through a foxglove::SceneBuilder, and what it makes is written to three more channels beside
// the native ones (foxglove/bodies, foxglove/tools: foxglove::SceneUpdate; foxglove/tf:
// foxglove::FrameTransform), with the schema text of client_examples/foxglove/foxglove_scene.idl.
// The native channels are not touched: same records, same bytes, same sequence numbers.
#pragma once

#include "foxglove/scene_builder.hpp"
#include "recorder/mcap_writer.hpp"

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace kudaku::recorder {

/// Whether and how kudaku-record writes the derived scene channels (on by default).
struct SceneRecording {
  bool enabled = true;
  foxglove::SceneOptions options;
};

/// Per derived channel, for the recorder's summary.
struct SceneChannelStats {
  std::string topic;
  std::string type;  // schema name
  uint64_t messages = 0;
  uint64_t bytes = 0;
};

class SceneChannels {
 public:
  /// Adds the two schemas and three channels to `writer`.
  SceneChannels(mcap::Writer& writer, foxglove::SceneOptions options);

  /// One recorded native sample: `log_time` as recorded, `source_time` its DDS source
  /// timestamp [ns]. Writes what it derives with the same log time.
  void on_sample(std::string_view topic, std::span<const uint8_t> cdr, uint64_t log_time,
                 int64_t source_time);

  std::vector<SceneChannelStats> stats() const;
  const foxglove::SceneStats& builder_stats() const noexcept { return builder_.stats(); }

 private:
  mcap::Writer& writer_;
  foxglove::SceneBuilder builder_;
  std::array<uint16_t, foxglove::kSceneChannelCount> channel_{};
  std::array<uint32_t, foxglove::kSceneChannelCount> sequence_{};
  std::vector<foxglove::DerivedMessage> out_;
};

}  // namespace kudaku::recorder
