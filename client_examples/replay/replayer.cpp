#include "replayer.hpp"

#include "recorder/recorder.hpp"

#include <dds/ddsi/ddsi_serdata.h>
#include <dds/ddsrt/iovec.h>

#include <unistd.h>

#include <chrono>
#include <cstring>
#include <map>
#include <stdexcept>
#include <thread>

namespace kudaku::replay {

namespace {

using dds::TopicSpec;

const TopicSpec* find_spec(const std::string& topic) { return dds::find_topic_spec(topic); }

// Cyclone 0.10 has no public getter for a topic's sertype (the object that turns bytes into a
// serdata). A serdata delivered locally carries it: a probe writer and reader of the topic in a
// partition of their own (which no other reader or writer matches) exchange one zero sample,
// and the reader's serdata->type is the sertype the replay writer uses.
const ddsi_sertype* probe_sertype(dds_entity_t participant, dds_entity_t topic,
                                  const TopicSpec& s) {
  const std::string partition =
      "kudaku-replay-sertype-probe-" + std::to_string(static_cast<long long>(::getpid()));
  dds::Qos pq;
  dds_qset_partition1(pq.get(), partition.c_str());
  dds::Entity pub(dds::check_entity(dds_create_publisher(participant, pq.get(), nullptr),
                                    "dds_create_publisher", s.name));
  dds::Entity sub(dds::check_entity(dds_create_subscriber(participant, pq.get(), nullptr),
                                    "dds_create_subscriber", s.name));
  dds::Qos q;
  q.reliable().keep_last(1).volatile_durability().deadline(DDS_INFINITY);
  dds::Entity rd(dds::check_entity(dds_create_reader(sub.get(), topic, q.get(), nullptr),
                                   "dds_create_reader", s.name));
  dds::Entity wr(dds::check_entity(dds_create_writer(pub.get(), topic, q.get(), nullptr),
                                   "dds_create_writer", s.name));
  std::vector<unsigned char> sample(s.descriptor->m_size, 0);  // zero: empty sequences
  for (int attempt = 0; attempt < 500; ++attempt) {
    dds_publication_matched_status_t m{};
    if (dds_get_publication_matched_status(wr.get(), &m) == DDS_RETCODE_OK &&
        m.current_count > 0)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  dds::check(dds_write(wr.get(), sample.data()), "dds_write (sertype probe)", s.name);
  for (int attempt = 0; attempt < 500; ++attempt) {
    ddsi_serdata* sd = nullptr;
    dds_sample_info_t info{};
    if (dds_takecdr(rd.get(), &sd, 1, &info, DDS_ANY_STATE) == 1) {
      const ddsi_sertype* type = sd->type;
      ddsi_serdata_unref(sd);
      return type;  // owned by the topic, which outlives the writer
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  throw std::runtime_error(std::string("cannot determine the serialized type of ") + s.name);
}

}  // namespace

CdrWriter::CdrWriter(dds_entity_t participant, const std::string& topic) : topic_(topic) {
  const TopicSpec* s = find_spec(topic);
  if (s == nullptr) throw std::runtime_error("'" + topic + "' is not a kudaku topic");
  topic_entity_ = dds::Entity(dds::check_entity(
      dds_create_topic(participant, s->descriptor, s->name, dds::preset_qos(s->preset).get(),
                       nullptr),
      "dds_create_topic", s->name));
  sertype_ = probe_sertype(participant, topic_entity_.get(), *s);
  // The topic's preset, deadline included (the server's readers request one and match only a
  // writer that offers it; a missed offered deadline is just a status here), with a deep history
  // for the reliable topics so a burst is not squashed into its last sample (WorldSnapshot, whose
  // samples can be megabytes each, keeps a few).
  dds::Qos qos = dds::preset_qos(s->preset);
  reliable_ = s->preset == dds::QosPreset::kTopology || s->preset == dds::QosPreset::kControl ||
              s->preset == dds::QosPreset::kSnapshot || s->preset == dds::QosPreset::kInput ||
              s->preset == dds::QosPreset::kSurface;
  if (reliable_)
    qos.reliable(DDS_SECS(1))
        .keep_last(s->preset == dds::QosPreset::kSnapshot ? dds::kSnapshotReaderDepth : 4096);
  writer_ = dds::Entity(dds::check_entity(
      dds_create_writer(participant, topic_entity_.get(), qos.get(), nullptr),
      "dds_create_writer", s->name));
}

CdrWriter::~CdrWriter() = default;

dds_return_t CdrWriter::write(std::span<const uint8_t> cdr) {
  ddsrt_iovec_t iov{};
  iov.iov_base = const_cast<uint8_t*>(cdr.data());
  iov.iov_len = static_cast<decltype(iov.iov_len)>(cdr.size());
  if (cdr.size() < 4) return DDS_RETCODE_BAD_PARAMETER;
  ddsi_serdata* sd = ddsi_serdata_from_ser_iov(sertype_, SDK_DATA, 1, &iov, cdr.size());
  if (sd == nullptr) return DDS_RETCODE_BAD_PARAMETER;
  return dds_writecdr(writer_.get(), sd);  // consumes the reference
}

uint32_t CdrWriter::matched_readers() const {
  dds_publication_matched_status_t m{};
  if (dds_get_publication_matched_status(writer_.get(), &m) != DDS_RETCODE_OK) return 0;
  return m.current_count;
}

void CdrWriter::wait_for_acks(dds_duration_t timeout) const {
  if (reliable_) (void)dds_wait_for_acks(writer_.get(), timeout);
}

Selection select_topics(const mcap::Reader& reader, const std::vector<std::string>& patterns,
                        double from_seconds) {
  Selection sel;
  sel.file_start = reader.start_time();
  sel.file_end = reader.end_time();
  sel.from_time = sel.file_start + static_cast<uint64_t>(from_seconds * 1e9);
  for (const auto& [id, ch] : reader.channels()) {
    if (ch.message_encoding != "cdr" || find_spec(ch.topic) == nullptr) continue;
    if (!recorder::topic_selected(patterns, ch.topic)) continue;
    const uint64_t last = reader.channel_last_time(id);
    const auto count = reader.message_counts().find(id);
    const bool has_messages =
        !reader.message_counts_exact() ||
        (count != reader.message_counts().end() && count->second > 0);
    if (!has_messages || last < sel.from_time) continue;
    std::size_t w = sel.topics.size();
    for (std::size_t i = 0; i < sel.topics.size(); ++i)
      if (sel.topics[i] == ch.topic) w = i;
    if (w == sel.topics.size()) sel.topics.push_back(ch.topic);
    sel.writer_of[id] = w;
    if (count != reader.message_counts().end()) sel.messages += count->second;
  }
  return sel;
}

}  // namespace kudaku::replay
