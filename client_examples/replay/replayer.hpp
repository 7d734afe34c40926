// The publishing side of kudaku-replay: one DDS writer per recorded kudaku topic that writes a
// recorded sample's CDR bytes unchanged (Cyclone's serdata interface, dds_writecdr), and the
// replay schedule (which messages, when).
#pragma once

#include "dds/kudaku_dds.hpp"
#include "mcap/reader.hpp"

#include <dds/dds.h>

#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

struct ddsi_sertype;

namespace kudaku::replay {

/// A writer of one kudaku topic that publishes serialized samples (4-byte encapsulation header
/// then XCDR, exactly as kudaku-record stores them).
class CdrWriter {
 public:
  /// Throws std::runtime_error for a topic name that is not one of idl/kudaku.idl's.
  CdrWriter(dds_entity_t participant, const std::string& topic);
  ~CdrWriter();
  CdrWriter(const CdrWriter&) = delete;
  CdrWriter& operator=(const CdrWriter&) = delete;

  /// Writes one serialized sample. DDS_RETCODE_BAD_PARAMETER for bytes Cyclone cannot
  /// deserialize into this topic's type (it validates them), otherwise dds_writecdr's result.
  dds_return_t write(std::span<const uint8_t> cdr);
  uint32_t matched_readers() const;
  bool reliable() const noexcept { return reliable_; }
  /// Waits until reliable readers acknowledged everything (no-op for best-effort).
  void wait_for_acks(dds_duration_t timeout) const;
  const std::string& topic() const noexcept { return topic_; }

 private:
  std::string topic_;
  bool reliable_ = false;
  dds::Entity topic_entity_;
  dds::Entity writer_;
  const ddsi_sertype* sertype_ = nullptr;
};

/// What a replay publishes: the messages of the selected kudaku `cdr` channels with log_time >=
/// the session's first log time + from_seconds, read from an mcap::Reader in log-time order.
struct Selection {
  std::vector<std::string> topics;            // one writer each: the selected topics with messages
  std::map<uint16_t, std::size_t> writer_of;  // the reader's channel id -> index in topics
  uint64_t from_time = 0;                     // the first log time replayed
  uint64_t file_start = 0, file_end = 0;      // the session's first and last log time
  uint64_t messages = 0;  // recorded messages of the selected channels (the whole session)
};

/// The selection of `reader`'s channels by `patterns` (recorder::topic_selected()); a topic
/// whose messages all lie before `from_seconds` has no writer.
Selection select_topics(const mcap::Reader& reader, const std::vector<std::string>& patterns,
                        double from_seconds);

}  // namespace kudaku::replay
