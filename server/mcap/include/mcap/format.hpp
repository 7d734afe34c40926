// What the MCAP writer (kudaku-record) and reader (kudaku-replay, tests) share of the format
// (https://mcap.dev/spec): the magic, the record opcodes, and the CRC-32 the records carry.
#pragma once

#include <cstdint>
#include <span>

namespace kudaku::mcap {

/// The magic at both ends of a file: 0x89 "MCAP" '0' "\r\n".
inline constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// CRC-32 (IEEE 802.3 / ISO-HDLC, reflected, as zlib) of `data`, continuing from `crc` (0 to
/// start).
std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc = 0) noexcept;

}  // namespace kudaku::mcap
