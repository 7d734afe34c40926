#include "recorder/recorder.hpp"

#include "recorder/tick_gaps.hpp"

#include "dds/kudaku_dds.hpp"
#include "kudaku_idl_text.hpp"

#include <dds/ddsi/ddsi_serdata.h>
#include <fnmatch.h>

#include <algorithm>
#include <array>
#include <stdexcept>

namespace kudaku::recorder {

std::string_view kudaku_idl_text() noexcept { return kKudakuIdlText; }

namespace {

constexpr std::string_view kPrefix = "kudaku/";

}  // namespace

std::vector<std::string> all_topic_names() {
  std::vector<std::string> names;
  for (const auto& s : dds::kAllTopics) names.emplace_back(s.name);
  return names;
}

bool topic_selected(const std::vector<std::string>& patterns, std::string_view topic) {
  if (patterns.empty()) return true;
  const std::string full(topic);
  const std::string shortname =
      topic.substr(0, kPrefix.size()) == kPrefix ? full.substr(kPrefix.size()) : full;
  for (const auto& p : patterns)
    if (fnmatch(p.c_str(), full.c_str(), 0) == 0 || fnmatch(p.c_str(), shortname.c_str(), 0) == 0)
      return true;
  return false;
}

struct Recorder::Topic {
  TopicStats stats;
  dds::Entity topic;
  dds::Entity reader;
  dds::Entity readcond;
  uint16_t channel = 0;
  uint32_t sequence = 0;
  std::unique_ptr<TickGaps> gaps;  // null: not a per-tick topic
};

Recorder::Recorder(dds_entity_t participant, const std::vector<std::string>& patterns,
                   const std::string& output, mcap::WriterOptions options,
                   SceneRecording scene) {
  for (const auto& s : dds::kAllTopics) {
    if (!topic_selected(patterns, s.name)) continue;
    auto t = std::make_unique<Topic>();
    t->stats.topic = s.name;
    t->stats.type = s.descriptor->m_typename;
    if (TickGaps g(s.name); g.tracked()) t->gaps = std::make_unique<TickGaps>(s.name);
    // The topic's preset (reliability and durability must match the writers'), with a deep
    // history so a burst between two takes is kept, and no deadline request (matches any
    // offered deadline, raises no deadline-missed status).
    // WorldSnapshot samples can be megabytes each: a few of them, within resource limits.
    dds::Qos qos = dds::preset_qos(s.preset);
    qos.keep_last(kHistoryDepth).deadline(DDS_INFINITY);
    if (s.preset == dds::QosPreset::kSnapshot)
      qos.keep_last(dds::kSnapshotReaderDepth)
          .resource_limits(dds::kSnapshotReaderDepth, 1, dds::kSnapshotReaderDepth);
    t->topic = dds::Entity(dds::check_entity(
        dds_create_topic(participant, s.descriptor, s.name, dds::preset_qos(s.preset).get(),
                         nullptr),
        "dds_create_topic", s.name));
    t->reader = dds::Entity(dds::check_entity(
        dds_create_reader(participant, t->topic.get(), qos.get(), nullptr), "dds_create_reader",
        s.name));
    t->readcond = dds::Entity(dds::check_entity(
        dds_create_readcondition(t->reader.get(), DDS_ANY_STATE), "dds_create_readcondition",
        s.name));
    topics_.push_back(std::move(t));
  }
  if (topics_.empty()) throw std::runtime_error("no kudaku topic matches the --topics patterns");
  waitset_ = dds::check_entity(dds_create_waitset(participant), "dds_create_waitset");
  for (const auto& t : topics_)
    dds::check(dds_waitset_attach(waitset_, t->readcond.get(), 0), "dds_waitset_attach",
               t->stats.topic);

  writer_ = std::make_unique<mcap::Writer>(output, std::move(options));
  const std::string_view idl = kudaku_idl_text();
  const std::span<const uint8_t> idl_bytes(reinterpret_cast<const uint8_t*>(idl.data()),
                                           idl.size());
  for (const auto& t : topics_) {
    const uint16_t schema = writer_->add_schema(t->stats.type, "omgidl", idl_bytes);
    t->channel = writer_->add_channel(schema, t->stats.topic, "cdr");
  }
  auto recorded = [&](std::string_view topic) {
    for (const auto& t : topics_)
      if (t->stats.topic == topic) return true;
    return false;
  };
  if (scene.enabled && std::all_of(foxglove::kSceneRequiredTopics.begin(),
                                   foxglove::kSceneRequiredTopics.end(), recorded))
    scene_ = std::make_unique<SceneChannels>(*writer_, std::move(scene.options));
  writer_->flush();
  last_flush_ = dds_time();
}

Recorder::~Recorder() {
  try {
    close();
  } catch (...) {
  }
  if (waitset_ > 0) (void)dds_delete(waitset_);
}

uint64_t Recorder::poll(dds_duration_t timeout) {
  if (!writer_) return 0;
  (void)dds_waitset_wait(waitset_, nullptr, 0, timeout);
  constexpr uint32_t kBatch = 64;
  std::array<ddsi_serdata*, kBatch> data{};
  std::array<dds_sample_info_t, kBatch> info{};
  uint64_t written = 0;
  for (auto& t : topics_) {
    for (;;) {
      const dds_return_t n =
          dds_takecdr(t->reader.get(), data.data(), kBatch, info.data(), DDS_ANY_STATE);
      if (n <= 0) break;
      const auto now = static_cast<uint64_t>(dds_time());
      for (dds_return_t i = 0; i < n; ++i) {
        if (info[i].valid_data) {
          // The standard serialized form: 4-byte encapsulation header, then XCDR.
          const uint32_t size = ddsi_serdata_size(data[i]);
          buffer_.resize(size);
          ddsi_serdata_to_ser(data[i], 0, size, buffer_.data());
          writer_->write_message(t->channel, ++t->sequence, now,
                                 static_cast<uint64_t>(info[i].source_timestamp), buffer_);
          if (scene_) scene_->on_sample(t->stats.topic, buffer_, now, info[i].source_timestamp);
          ++t->stats.messages;
          t->stats.bytes += size;
          if (t->gaps) t->stats.gaps += t->gaps->on_sample(buffer_);
          ++written;
        }
        ddsi_serdata_unref(data[i]);
      }
      if (static_cast<uint32_t>(n) < kBatch) break;
    }
  }
  const dds_time_t now = dds_time();
  if (now - last_flush_ >= flush_interval) {
    writer_->flush();
    last_flush_ = now;
  }
  return written;
}

void Recorder::flush() {
  if (writer_) writer_->flush();
}

void Recorder::close() {
  if (!writer_) return;
  stats();  // last status readings
  if (scene_) closed_scene_ = scene_->stats();
  scene_.reset();
  std::unique_ptr<mcap::Writer> w = std::move(writer_);
  w->close();
  closed_bytes_ = w->stats().file_bytes;
  closed_messages_ = w->stats().messages;
  closed_uncompressed_ = w->stats().uncompressed_bytes;
  closed_files_ = w->files();
}

std::vector<TopicStats> Recorder::stats() {
  std::vector<TopicStats> out;
  for (auto& t : topics_) {
    dds_sample_lost_status_t lost{};
    if (dds_get_sample_lost_status(t->reader.get(), &lost) == DDS_RETCODE_OK)
      t->stats.lost = lost.total_count;
    dds_sample_rejected_status_t rej{};
    if (dds_get_sample_rejected_status(t->reader.get(), &rej) == DDS_RETCODE_OK)
      t->stats.rejected = rej.total_count;
    dds_subscription_matched_status_t m{};
    if (dds_get_subscription_matched_status(t->reader.get(), &m) == DDS_RETCODE_OK)
      t->stats.matched_writers = m.current_count;
    out.push_back(t->stats);
  }
  return out;
}

std::vector<SceneChannelStats> Recorder::scene_stats() const {
  return scene_ ? scene_->stats() : closed_scene_;
}

uint64_t Recorder::messages() const noexcept {
  return writer_ ? writer_->stats().messages : closed_messages_;
}
uint64_t Recorder::file_bytes() const noexcept {
  return writer_ ? writer_->stats().file_bytes : closed_bytes_;
}
uint64_t Recorder::uncompressed_bytes() const noexcept {
  return writer_ ? writer_->stats().uncompressed_bytes : closed_uncompressed_;
}
std::vector<mcap::WrittenFile> Recorder::files() const {
  return writer_ ? writer_->files() : closed_files_;
}

}  // namespace kudaku::recorder
