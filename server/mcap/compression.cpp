#include "mcap/compression.hpp"

#include <lz4frame.h>
#include <zstd.h>

#include <stdexcept>

namespace kudaku::mcap {

std::string_view record_name(Compression c) noexcept {
  switch (c) {
    case Compression::kZstd: return "zstd";
    case Compression::kLz4: return "lz4";
    case Compression::kNone: break;
  }
  return "";
}

std::string_view option_name(Compression c) noexcept {
  return c == Compression::kNone ? "none" : record_name(c);
}

std::optional<Compression> parse_compression(std::string_view name) noexcept {
  for (const Compression c : {Compression::kNone, Compression::kZstd, Compression::kLz4})
    if (name == option_name(c)) return c;
  return std::nullopt;
}

int default_level(Compression c) noexcept { return c == Compression::kZstd ? 3 : 0; }

std::pair<int, int> level_range(Compression c) noexcept {
  switch (c) {
    case Compression::kZstd: return {1, ZSTD_maxCLevel()};
    case Compression::kLz4: return {0, LZ4F_compressionLevel_max()};
    case Compression::kNone: break;
  }
  return {0, 0};
}

Compressor::Compressor(Compression c, std::optional<int> level)
    : compression_(c), level_(level.value_or(default_level(c))) {
  const auto [lo, hi] = level_range(c);
  if (level_ < lo || level_ > hi)
    throw std::invalid_argument("compression level " + std::to_string(level_) + " of " +
                                std::string(option_name(c)) + " is outside [" +
                                std::to_string(lo) + ", " + std::to_string(hi) + "]");
  if (c == Compression::kZstd) {
    ZSTD_CCtx* z = ZSTD_createCCtx();
    if (z == nullptr) throw std::runtime_error("zstd: cannot create a compression context");
    ZSTD_CCtx_setParameter(z, ZSTD_c_compressionLevel, level_);
    ZSTD_CCtx_setParameter(z, ZSTD_c_checksumFlag, 0);  // the chunk's CRC covers the records
    context_ = z;
  }
}

Compressor::~Compressor() {
  if (compression_ == Compression::kZstd) ZSTD_freeCCtx(static_cast<ZSTD_CCtx*>(context_));
}

void Compressor::compress(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& out) {
  switch (compression_) {
    case Compression::kNone:
      out.assign(in.begin(), in.end());
      return;
    case Compression::kZstd: {
      out.resize(ZSTD_compressBound(in.size()));
      const std::size_t n = ZSTD_compress2(static_cast<ZSTD_CCtx*>(context_), out.data(),
                                           out.size(), in.data(), in.size());
      if (ZSTD_isError(n)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(n));
      out.resize(n);
      return;
    }
    case Compression::kLz4: {
      LZ4F_preferences_t prefs{};
      prefs.compressionLevel = level_;
      prefs.frameInfo.contentSize = in.size();  // lets a reader check the size up front
      out.resize(LZ4F_compressFrameBound(in.size(), &prefs));
      const std::size_t n = LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(),
                                               &prefs);
      if (LZ4F_isError(n))
        throw std::runtime_error(std::string("lz4: ") + LZ4F_getErrorName(n));
      out.resize(n);
      return;
    }
  }
}

void decompress(std::string_view name, std::span<const std::uint8_t> in,
                std::uint64_t uncompressed_size, std::vector<std::uint8_t>& out) {
  if (uncompressed_size > kMaxChunkBytes)
    throw std::runtime_error("chunk of " + std::to_string(uncompressed_size) +
                             " uncompressed bytes, more than the " +
                             std::to_string(kMaxChunkBytes) + " a chunk may hold");
  // The record's names: "" (none), "zstd", "lz4".
  const std::optional<Compression> c =
      name.empty() ? std::optional(Compression::kNone) : parse_compression(name);
  if (!c || (*c == Compression::kNone && !name.empty()))
    throw std::runtime_error("chunk compression '" + std::string(name) +
                             "' is not supported (zstd, lz4 or none)");
  out.resize(static_cast<std::size_t>(uncompressed_size));
  switch (*c) {
    case Compression::kNone:
      if (in.size() != uncompressed_size)
        throw std::runtime_error("uncompressed chunk of " + std::to_string(in.size()) +
                                 " bytes says it has " + std::to_string(uncompressed_size));
      std::copy(in.begin(), in.end(), out.begin());
      return;
    case Compression::kZstd: {
      const std::size_t n = ZSTD_decompress(out.data(), out.size(), in.data(), in.size());
      if (ZSTD_isError(n))
        throw std::runtime_error(std::string("zstd chunk does not decompress: ") +
                                 ZSTD_getErrorName(n));
      if (n != uncompressed_size)
        throw std::runtime_error("zstd chunk decompresses to " + std::to_string(n) +
                                 " bytes, not the " + std::to_string(uncompressed_size) +
                                 " it says");
      return;
    }
    case Compression::kLz4: {
      LZ4F_dctx* d = nullptr;
      if (LZ4F_isError(LZ4F_createDecompressionContext(&d, LZ4F_VERSION)))
        throw std::runtime_error("lz4: cannot create a decompression context");
      std::size_t in_pos = 0, out_pos = 0, hint = 1;
      while (hint != 0 && in_pos < in.size()) {
        std::size_t out_n = out.size() - out_pos, in_n = in.size() - in_pos;
        hint = LZ4F_decompress(d, out.data() + out_pos, &out_n, in.data() + in_pos, &in_n,
                               nullptr);
        if (LZ4F_isError(hint)) {
          LZ4F_freeDecompressionContext(d);
          throw std::runtime_error(std::string("lz4 chunk does not decompress: ") +
                                   LZ4F_getErrorName(hint));
        }
        in_pos += in_n;
        out_pos += out_n;
        if (in_n == 0 && out_n == 0) break;  // no progress: output full
      }
      LZ4F_freeDecompressionContext(d);
      if (hint != 0 || in_pos != in.size() || out_pos != out.size())
        throw std::runtime_error("lz4 chunk does not decompress to exactly the " +
                                 std::to_string(uncompressed_size) + " bytes it says");
      return;
    }
  }
}

}  // namespace kudaku::mcap
