// A small MCAP writer (https://mcap.dev/spec, major version 0), written for kudaku-record.
//
// File layout it produces:
//   Magic Header [Metadata] [Schema|Channel]* (Chunk MessageIndex*)* ... DataEnd
//   Schema* Channel* Statistics [MetadataIndex] ChunkIndex* SummaryOffset* Footer Magic
// Schemas and channels are written to the data section (outside chunks) as soon as they are
// added; messages are gathered into a chunk that is compressed (zstd by default, lz4 or none)
// and written, with one Message Index per channel after it, by flush() or when its records
// reach chunk_size. Every flush() ends with fflush(), so a process killed with -9 leaves a file
// whose records up to the last flush are complete (recover_mcap() finishes such a file).
//
// Splitting (split_bytes, split_duration_ns): the recording is written as numbered files
// (split_part_path(): name-0000.mcap, name-0001.mcap, ...), each a complete MCAP file with its
// own summary and index. A file ends at the first chunk boundary once it holds split_bytes or
// spans split_duration_ns of log time; the next one starts with the same Header, Schemas and
// Channels (same ids), and every part carries a "kudaku.split" Metadata record (session, part,
// base) by which readers put the set back together. Sequence numbers go on across parts.
//
// CRCs: CRC-32 (IEEE 802.3, reflected, as zlib). DataEnd.data_section_crc covers every byte
// from the start of the file (leading magic included, as the reference writers do) up to the
// DataEnd record; Footer.summary_crc covers the summary section, the summary offset section and
// the footer up to and including summary_offset_start; each chunk carries the CRC of its
// uncompressed records.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mcap/compression.hpp"
#include "mcap/format.hpp"

namespace kudaku::recorder::mcap {

// The magic, the opcodes and the CRC are the clients' shared MCAP format definitions.
using ::kudaku::mcap::kMagic;
using ::kudaku::mcap::Opcode;
using enum ::kudaku::mcap::Opcode;
using ::kudaku::mcap::crc32;

/// Little-endian serialisation into a byte vector.
class Buffer {
 public:
  void u8(uint8_t v) { bytes_.push_back(v); }
  void u16(uint16_t v) { le(v, 2); }
  void u32(uint32_t v) { le(v, 4); }
  void u64(uint64_t v) { le(v, 8); }
  void str(std::string_view s) {
    u32(static_cast<uint32_t>(s.size()));
    raw(s.data(), s.size());
  }
  void raw(const void* p, std::size_t n) {
    const auto* b = static_cast<const uint8_t*>(p);
    bytes_.insert(bytes_.end(), b, b + n);
  }
  /// Writes a record: opcode, uint64 content length, content.
  void record(uint8_t op, const Buffer& content) {
    u8(op);
    u64(content.size());
    raw(content.data(), content.size());
  }
  const uint8_t* data() const noexcept { return bytes_.data(); }
  std::size_t size() const noexcept { return bytes_.size(); }
  void clear() noexcept { bytes_.clear(); }
  std::span<const uint8_t> span() const noexcept { return {bytes_.data(), bytes_.size()}; }

 private:
  void le(uint64_t v, int n) {
    for (int i = 0; i < n; ++i) bytes_.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  std::vector<uint8_t> bytes_;
};

using ::kudaku::mcap::Compression;

struct WriterOptions {
  std::string profile;                    // Header.profile ("" = none)
  std::string library = "kudaku-record";  // Header.library
  std::size_t chunk_size = 4u << 20;      // a chunk is written once its records reach this
  Compression compression = Compression::kZstd;
  std::optional<int> compression_level;   // default: mcap::default_level(compression)
  uint64_t split_bytes = 0;               // 0: one file
  uint64_t split_duration_ns = 0;         // 0: one file
};

/// Counts of what a writer has written (for the recorder's display and summary).
struct WriterStats {
  uint64_t messages = 0;
  uint64_t chunks = 0;
  uint64_t file_bytes = 0;          // bytes handed to the files so far (all parts)
  uint64_t uncompressed_bytes = 0;  // what the chunks' records would have taken uncompressed
};

/// One file a writer wrote (or is writing).
struct WrittenFile {
  std::string path;
  uint64_t bytes = 0;
  uint64_t messages = 0;
};

/// Writes one MCAP file. Not thread-safe. Errors (cannot open, a failed write) throw
/// std::runtime_error; the destructor closes the file properly if close() was not called.
class Writer {
 public:
  /// `path` is the file, or with splitting the name the parts are numbered from (which is not
  /// written itself). Throws std::invalid_argument for a bad compression level.
  Writer(const std::string& path, WriterOptions options = {});
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// Adds a Schema record; returns its id (1, 2, ...).
  uint16_t add_schema(std::string_view name, std::string_view encoding,
                      std::span<const uint8_t> data);
  /// Adds a Channel record; returns its id (1, 2, ...).
  uint16_t add_channel(uint16_t schema_id, std::string_view topic,
                       std::string_view message_encoding,
                       const std::map<std::string, std::string>& metadata = {});
  /// Adds a Metadata record (with a Metadata Index in the summary) to this and every later part.
  void add_metadata(std::string_view name, const std::map<std::string, std::string>& metadata);
  /// Appends a Message to the open chunk (written when it is full or on flush()).
  void write_message(uint16_t channel_id, uint32_t sequence, uint64_t log_time,
                     uint64_t publish_time, std::span<const uint8_t> data);
  /// Writes the open chunk (if any) and its message indexes, then fflush()es the file.
  void flush();
  /// Flushes, writes DataEnd, the summary section, summary offsets, footer and magic; closes.
  void close();

  const WriterStats& stats() const noexcept { return stats_; }
  /// Messages written per channel id (all parts).
  const std::map<uint16_t, uint64_t>& channel_counts() const noexcept { return channel_counts_; }
  /// The files written so far, the open one last.
  const std::vector<WrittenFile>& files() const noexcept { return files_; }

 private:
  struct SchemaInfo {
    uint16_t id;
    std::string name, encoding;
    std::vector<uint8_t> data;
  };
  struct ChannelInfo {
    uint16_t id, schema_id;
    std::string topic, encoding;
    std::map<std::string, std::string> metadata;
  };
  struct MetadataInfo {
    std::string name;
    std::map<std::string, std::string> entries;
  };
  struct ChunkIndexInfo {
    uint64_t start_time, end_time, offset, length;
    std::map<uint16_t, uint64_t> index_offsets;
    uint64_t index_length, compressed_size, uncompressed_size;
  };
  struct MetadataIndexInfo {
    uint64_t offset, length;
    std::string name;
  };

  void put(const Buffer& b);  // writes to the file, updating offset and data CRC
  void put(std::span<const uint8_t> b);
  void put_record(uint8_t op, const Buffer& content);
  void open_part();         // opens the next file: header, metadata, schemas, channels
  void finish_part();       // DataEnd, summary, footer; closes the file
  void write_chunk();
  bool split_due() const;
  void write_metadata(const MetadataInfo& m);
  static void schema_content(Buffer& b, const SchemaInfo& s);
  static void channel_content(Buffer& b, const ChannelInfo& c);

  WriterOptions options_;
  std::string path_;
  ::kudaku::mcap::Compressor compressor_;
  std::FILE* file_ = nullptr;
  unsigned part_ = 0;
  std::string split_session_;
  uint64_t offset_ = 0;
  uint32_t data_crc_ = 0;
  bool in_summary_ = false;  // once DataEnd is written, the data CRC stops
  uint64_t closed_bytes_ = 0;  // of the finished parts

  std::vector<SchemaInfo> schemas_;
  std::vector<ChannelInfo> channels_;
  std::vector<MetadataInfo> metadata_;
  std::map<uint16_t, uint64_t> channel_counts_;
  WriterStats stats_;
  std::vector<WrittenFile> files_;

  // The open part: its index and counts.
  std::vector<ChunkIndexInfo> chunk_indexes_;
  std::vector<MetadataIndexInfo> metadata_indexes_;
  std::map<uint16_t, uint64_t> part_counts_;
  uint64_t part_messages_ = 0, start_time_ = 0, end_time_ = 0;

  // The open chunk: its records, and per channel (log_time, offset in records) pairs.
  Buffer chunk_;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_index_;
  uint64_t chunk_start_ = 0, chunk_end_ = 0;
  Buffer scratch_;
  std::vector<uint8_t> compressed_;
};

/// What recover_mcap() found.
struct RecoverResult {
  uint64_t messages = 0;
  uint64_t schemas = 0;
  uint64_t channels = 0;
  uint64_t chunks = 0;
  uint64_t input_bytes = 0;
  uint64_t used_bytes = 0;   // bytes of the input that were complete records
  bool was_complete = false; // the input already had a DataEnd record
};

/// Reads `in` (an MCAP file, possibly truncated by a killed writer) with the streaming reader,
/// keeps every Schema, Channel and Message of its complete records (whole chunks, compressed or
/// not), and writes a finished file `out` with summary and index, compressed as `options` say;
/// a part of a split recording stays one (its kudaku.split metadata is kept). Memory does not
/// grow with the file. Throws std::runtime_error if `in` is not MCAP or cannot be read.
RecoverResult recover_mcap(const std::string& in, const std::string& out,
                           WriterOptions options = {});

}  // namespace kudaku::recorder::mcap
