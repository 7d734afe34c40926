// Chunk compression of kudaku's MCAP files (https://mcap.dev/spec, "Chunk"): zstd (a Zstandard
// frame, the default of kudaku-record), lz4 (an LZ4 frame) or none. The names are the ones the
// Chunk and Chunk Index records carry ("zstd", "lz4", "").
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace kudaku::mcap {

enum class Compression { kNone, kZstd, kLz4 };

/// The largest uncompressed chunk a reader accepts (a hostile size field must not make it
/// allocate more); kudaku-record writes chunks of at most its chunk size (4 MiB by default).
inline constexpr std::uint64_t kMaxChunkBytes = 256ull << 20;

/// The record's name of `c`: "", "zstd", "lz4".
std::string_view record_name(Compression c) noexcept;
/// What a user types: "none", "zstd", "lz4".
std::string_view option_name(Compression c) noexcept;
/// From a user's name ("none", "zstd", "lz4"); nullopt for anything else.
std::optional<Compression> parse_compression(std::string_view name) noexcept;
/// The default level of `c` (zstd 3; lz4 0, its fast default; none 0) and the allowed range.
int default_level(Compression c) noexcept;
std::pair<int, int> level_range(Compression c) noexcept;

/// Compresses one chunk's records. Keeps its context between calls (one per writer); not
/// thread-safe.
class Compressor {
 public:
  /// Throws std::invalid_argument for a level outside level_range(c).
  explicit Compressor(Compression c, std::optional<int> level = std::nullopt);
  ~Compressor();
  Compressor(const Compressor&) = delete;
  Compressor& operator=(const Compressor&) = delete;

  Compression compression() const noexcept { return compression_; }
  /// `in` compressed into `out` (replaced). Throws std::runtime_error if the library fails.
  void compress(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& out);

 private:
  Compression compression_;
  int level_;
  void* context_ = nullptr;  // ZSTD_CCtx* (lz4 compresses each frame on its own)
};

/// Decompresses one chunk's records compressed with `record_name` ("", "zstd", "lz4") into
/// `out` (resized to exactly `uncompressed_size`). Throws std::runtime_error for an unknown
/// compression, a size above kMaxChunkBytes, damaged data, or data that does not decompress to
/// exactly `uncompressed_size` bytes.
void decompress(std::string_view record_name, std::span<const std::uint8_t> in,
                std::uint64_t uncompressed_size, std::vector<std::uint8_t>& out);

}  // namespace kudaku::mcap
