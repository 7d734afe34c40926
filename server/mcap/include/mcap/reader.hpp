// kudaku's MCAP reader (https://mcap.dev/spec) for kudaku-replay, kudaku-sim --verify and the
// tests: a streaming reader of one file or of the numbered files of a split recording, read as
// one session.
//
// Opening scans each file's data section record by record without reading the chunks' contents
// (their headers only: times, sizes, compression), collecting Schemas, Channels, the chunks'
// places and the Message Index counts; a file that ends before DataEnd (a killed recorder, a
// cut copy) is read up to its last complete record and reported as truncated. next() then
// decompresses chunks as the log-time order needs them and hands out their messages in
// log-time order (file order among equal times); a chunk's memory is freed once its last
// message was handed out. Memory therefore depends on the chunks that overlap in time (one or
// two for kudaku-record's files, which are written in time order), not on the length of the
// session; what stays is about 40 bytes per chunk (about 0.6 MiB an hour of kudaku-record).
// Chunk CRCs are checked; compressed chunks (zstd, lz4) are decompressed; the summary section
// is not needed and not read.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "mcap/format.hpp"

namespace kudaku::mcap {

struct Schema {
  uint16_t id = 0;
  std::string name;
  std::string encoding;
  std::vector<uint8_t> data;
};

struct Channel {
  uint16_t id = 0;
  uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;
  std::map<std::string, std::string> metadata;
};

/// One message handed out by Reader::next(); `data` stays valid until the next call of next()
/// or seek().
struct MessageView {
  uint16_t channel_id = 0;  // the session's channel id (Reader::channels())
  uint32_t sequence = 0;
  uint64_t log_time = 0;      // ns
  uint64_t publish_time = 0;  // ns
  std::span<const uint8_t> data;
  uint32_t file = 0;  // index into Reader::files(): the file (part) it was read from
};

/// One file of the session, as the opening scan found it.
struct FileInfo {
  std::string path;
  uint64_t size = 0;
  uint64_t complete_bytes = 0;  // bytes of complete records from the start (the whole file
                                // when it has its DataEnd)
  bool truncated = false;       // no DataEnd: cut or written by a killed recorder
  int split_part = -1;          // the "part" of its kudaku.split metadata, -1 without
  std::string split_session;
  std::string split_base;
  uint64_t chunks = 0;
};

/// What reading cost (for reports and the tests' memory bounds).
struct ReadStats {
  uint64_t chunks_loaded = 0;
  uint64_t messages = 0;
  uint64_t bytes_decompressed = 0;
  uint64_t peak_buffered_bytes = 0;  // the most chunk bytes held at once
  uint64_t peak_chunks = 0;          // the most chunks held at once
  uint64_t out_of_order = 0;         // messages earlier than the one before (lying chunk times)
};

class Reader {
 public:
  /// Opens `paths`: one file, or the files of one split recording in any order (a split set is
  /// ordered by its parts; files without split metadata by their first message time). Throws
  /// std::runtime_error naming the file and byte: cannot open, not MCAP, a malformed record
  /// before the torn tail, an unsupported compression, files of two different split recordings
  /// or two files of the same part.
  explicit Reader(std::vector<std::string> paths);
  explicit Reader(const std::string& path) : Reader(std::vector<std::string>{path}) {}
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  /// The session's schemas and channels. Files of one set that carry the same channel (topic,
  /// message encoding, schema) share one id.
  const std::map<uint16_t, Schema>& schemas() const noexcept { return schemas_; }
  const std::map<uint16_t, Channel>& channels() const noexcept { return channels_; }
  /// Throws std::out_of_range for an unknown id.
  const Channel& channel(uint16_t id) const { return channels_.at(id); }

  const std::vector<FileInfo>& files() const noexcept { return files_; }
  /// Any file of the session is truncated.
  bool truncated() const noexcept;
  /// Things the user should know that do not stop reading (a part of a split set missing).
  const std::vector<std::string>& warnings() const noexcept { return warnings_; }
  const std::string& profile() const noexcept { return profile_; }
  const std::string& library() const noexcept { return library_; }

  /// First and last message log time of the session, from the chunk headers (0, 0: none).
  uint64_t start_time() const noexcept { return start_time_; }
  uint64_t end_time() const noexcept { return end_time_; }
  /// Messages per channel from the Message Index records (exact when message_counts_exact()).
  const std::map<uint16_t, uint64_t>& message_counts() const noexcept { return counts_; }
  /// Every chunk has its Message Index records (a killed recorder's last chunk may not).
  bool message_counts_exact() const noexcept { return counts_exact_; }
  /// The end time of the last chunk with a message of `channel_id` (from the Message Index
  /// records; the session's end time for chunks without them; 0 if it has none).
  uint64_t channel_last_time(uint16_t channel_id) const;

  /// The next message in log-time order; false after the last one. Throws std::runtime_error
  /// for a damaged chunk (CRC, compression, a record longer than its chunk).
  bool next(MessageView& out);
  /// Starts again at the first message with log_time >= `log_time`.
  void seek(uint64_t log_time);

  const ReadStats& stats() const noexcept { return stats_; }

 private:
  struct File;
  struct ChunkRef;
  struct Slot;
  struct Pending;
  void scan(std::size_t file);
  void register_schema(std::size_t file, std::span<const uint8_t> content, uint64_t at);
  void register_channel(std::size_t file, std::span<const uint8_t> content, uint64_t at);
  void load(const ChunkRef& c);
  void push_message(const ChunkRef& c, uint32_t slot, std::span<const uint8_t> record,
                    uint64_t record_at, uint32_t index);
  void release(uint32_t slot);
  [[noreturn]] void fail(std::size_t file, const std::string& what, uint64_t at) const;

  std::vector<std::unique_ptr<File>> open_;
  std::vector<FileInfo> files_;
  std::map<uint16_t, Schema> schemas_;
  std::map<uint16_t, Channel> channels_;
  std::vector<ChunkRef> chunks_;  // by (start_time, order)
  std::vector<Slot> slots_;
  std::vector<uint32_t> free_slots_;
  std::vector<Pending> heap_;
  std::map<uint16_t, uint64_t> counts_, last_time_;
  std::vector<std::string> warnings_;
  std::string profile_, library_;
  bool counts_exact_ = true;
  uint64_t start_time_ = 0, end_time_ = 0;
  std::size_t next_chunk_ = 0;
  uint64_t seek_time_ = 0;
  uint64_t last_emitted_ = 0;
  int64_t held_slot_ = -1;  // the slot of the message handed out last, released on the next call
  uint64_t buffered_bytes_ = 0;
  std::vector<uint8_t> compressed_;
  ReadStats stats_;
};

/// The files a user's path names: the path itself when it exists; otherwise, when the parts of
/// a split recording written as `path` exist (split_part_path(path, 0), 1, ...), those; else the
/// path (whose opening then fails with its name).
std::vector<std::string> session_files(const std::string& path);
/// session_files() of each path, in the given order.
std::vector<std::string> session_files(const std::vector<std::string>& paths);

// ---- the whole session in memory (tests, small tools) ----------------------------------------

struct Message {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time = 0;      // ns
  uint64_t publish_time = 0;  // ns
  uint64_t data_offset = 0;   // into File::bytes
  uint64_t data_size = 0;
};

struct File {
  std::map<uint16_t, Schema> schemas;
  std::map<uint16_t, Channel> channels;
  /// In log-time order (file order among equal times), as Reader::next() hands them out.
  std::vector<Message> messages;
  std::string profile, library;  // from the Header record
  bool truncated = false;        // a file's data section ends before DataEnd: it was cut
  /// Every message's data, one after the other; Message offsets point into it.
  std::vector<uint8_t> bytes;

  std::span<const uint8_t> data(const Message& m) const noexcept {
    return {bytes.data() + m.data_offset, static_cast<std::size_t>(m.data_size)};
  }
  /// The channel of a message; throws std::out_of_range for an unknown channel id.
  const Channel& channel(const Message& m) const { return channels.at(m.channel_id); }
  /// Orders messages by log_time, keeping the order among equal times.
  void stable_sort_by_log_time();
};

/// Reads every message of `path` (or of the split set session_files(path) names) into memory
/// through Reader. Throws as Reader does.
File read_file(const std::string& path);

}  // namespace kudaku::mcap
