// The recording loop of kudaku-record: one reader per kudaku topic, serialized samples taken
// as Cyclone received them (dds_takecdr) and written as MCAP messages (docs/recording.md).
#pragma once

#include "recorder/foxglove_scene.hpp"
#include "recorder/mcap_writer.hpp"

#include <dds/dds.h>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace kudaku::recorder {

/// The full text of idl/kudaku.idl, embedded at build time: every Schema record's data.
std::string_view kudaku_idl_text() noexcept;

/// Every topic name of idl/kudaku.idl ("kudaku/ToolCommand", ...).
std::vector<std::string> all_topic_names();

/// Whether `topic` is selected: no patterns selects every topic; otherwise a shell glob
/// (fnmatch) must match the full name ("kudaku/Tool*") or the name without "kudaku/"
/// ("Sim*", "BodyState").
bool topic_selected(const std::vector<std::string>& patterns, std::string_view topic);

struct TopicStats {
  std::string topic;
  std::string type;         // schema name, e.g. "kudaku::ToolFeedback"
  uint64_t messages = 0;
  uint64_t bytes = 0;       // CDR payload bytes
  uint64_t lost = 0;        // DDS sample-lost status total
  uint64_t rejected = 0;    // DDS sample-rejected status total
  uint64_t gaps = 0;        // ticks missing from a per-tick topic (ToolInput, SimStatus)
  uint32_t matched_writers = 0;
};

/// Records the selected topics of a participant into one MCAP file. Not thread-safe: one
/// thread calls poll() in a loop (it is the only thread that takes and writes; Cyclone's own
/// threads are never blocked by it beyond the reader's history).
class Recorder {
 public:
  static constexpr int32_t kHistoryDepth = 4096;  // per instance: room for seconds at 1 kHz

  /// Throws std::runtime_error (no topic selected, DDS or file errors). With `scene` enabled
  /// (the default) the derived scene channels are written too, when the selected topics
  /// include BodyTopology and BodyState (scene_enabled() says whether they are).
  Recorder(dds_entity_t participant, const std::vector<std::string>& patterns,
           const std::string& output, mcap::WriterOptions options = {},
           SceneRecording scene = {});
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// Waits up to `timeout` [ns] for data, takes everything available and appends it to the
  /// file. Flushes a chunk every `flush_interval` of wall time. Returns messages written.
  uint64_t poll(dds_duration_t timeout);
  /// Writes the open chunk and fflush()es.
  void flush();
  /// Closes the file (summary, index, footer). Idempotent.
  void close();

  /// Per-topic counts; refreshes the lost/rejected statuses and matched writers.
  std::vector<TopicStats> stats();
  /// The derived scene channels' counts (empty without them).
  std::vector<SceneChannelStats> scene_stats() const;
  bool scene_enabled() const noexcept { return scene_ != nullptr || !closed_scene_.empty(); }
  uint64_t messages() const noexcept;
  uint64_t file_bytes() const noexcept;
  /// The chunks' records before compression (file_bytes() beside it gives the ratio).
  uint64_t uncompressed_bytes() const noexcept;
  /// The files written (one, or the parts of a split recording).
  std::vector<mcap::WrittenFile> files() const;

  dds_duration_t flush_interval = DDS_MSECS(250);

 private:
  struct Topic;
  std::vector<std::unique_ptr<Topic>> topics_;
  dds_entity_t waitset_ = 0;
  std::unique_ptr<mcap::Writer> writer_;
  std::unique_ptr<SceneChannels> scene_;  // after writer_: it refers to it
  std::vector<uint8_t> buffer_;
  dds_time_t last_flush_ = 0;
  uint64_t closed_bytes_ = 0, closed_messages_ = 0, closed_uncompressed_ = 0;
  std::vector<mcap::WrittenFile> closed_files_;
  std::vector<SceneChannelStats> closed_scene_;
};

}  // namespace kudaku::recorder
