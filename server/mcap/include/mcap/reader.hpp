// A small MCAP reader (https://mcap.dev/spec) for kudaku-replay, kudaku-sim --verify and the
// tests: reads a whole file into memory, validates the magic, walks the data section record by
// record (uncompressed chunks included, their CRC checked when set) and collects the Schemas,
// Channels and Messages. Compressed chunks are rejected with an error; summary and index records
// are not needed for a sequential read and are skipped. A file whose data section ends before
// DataEnd (a killed recorder) is read up to its last complete record and reported as truncated.
#pragma once

#include <cstdint>
#include <map>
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

struct Message {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time = 0;      // ns
  uint64_t publish_time = 0;  // ns
  uint64_t data_offset = 0;   // into File::bytes (chunks are uncompressed, so in place)
  uint64_t data_size = 0;
};

struct File {
  std::map<uint16_t, Schema> schemas;
  std::map<uint16_t, Channel> channels;
  /// In file order (the order they were written); stable_sort_by_log_time() reorders.
  std::vector<Message> messages;
  std::string profile, library;  // from the Header record
  bool truncated = false;        // the data section ends before DataEnd: the file was cut
  /// The whole file; Message offsets point into it.
  std::vector<uint8_t> bytes;

  std::span<const uint8_t> data(const Message& m) const noexcept {
    return {bytes.data() + m.data_offset, static_cast<std::size_t>(m.data_size)};
  }
  /// The channel of a message; throws std::out_of_range for an unknown channel id.
  const Channel& channel(const Message& m) const { return channels.at(m.channel_id); }
  /// Orders messages by log_time, keeping file order among equal times.
  void stable_sort_by_log_time();
};


/// Reads and parses `path`. Throws std::runtime_error (cannot open, not MCAP, malformed record,
/// compressed chunk, CRC mismatch).
File read_file(const std::string& path);

/// Parses an MCAP file already in memory (moved into the result).
File parse(std::vector<uint8_t> bytes);

}  // namespace kudaku::mcap
