// What the MCAP writer (kudaku-record) and reader (kudaku-replay, kudaku-sim --verify, tests)
// share of the format (https://mcap.dev/spec): the magic, the record opcodes, the CRC-32 the
// records carry, and how the files of a split recording are named and marked.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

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
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// CRC-32 (IEEE 802.3 / ISO-HDLC, reflected, as zlib) of `data`, continuing from `crc` (0 to
/// start).
std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc = 0) noexcept;

/// The Metadata record every file of a split recording carries: name kSplitMetadata, keys
/// "session" (the same in every file of one recording), "part" (0, 1, ... in recording order)
/// and "base" (the -o name the parts are numbered from).
inline constexpr std::string_view kSplitMetadata = "kudaku.split";

/// The name of part `part` of a split recording written as `base`: "dir/name.mcap" ->
/// "dir/name-0003.mcap" (four digits, more when needed).
std::string split_part_path(const std::string& base, unsigned part);

}  // namespace kudaku::mcap
