// A minimal MCAP reader written from the specification (https://mcap.dev/spec) for the tests:
// deliberately independent of client_examples/recorder's code (its own CRC, its own parsing,
// the compression libraries called directly).
#pragma once

#include <lz4frame.h>
#include <zstd.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace kudaku::recorder::test {

inline uint32_t spec_crc32(const uint8_t* p, std::size_t n) {
  uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c ^ 0xFFFFFFFFu;
}

struct Rec {
  uint8_t op;
  uint64_t offset;  // of the opcode in the file (or in the chunk's records)
  std::string body;
};

struct Reader {
  std::string d;
  std::size_t p = 0;
  explicit Reader(std::string data) : d(std::move(data)) {}
  uint64_t le(std::size_t at, int n) const {
    if (at + static_cast<std::size_t>(n) > d.size()) throw std::runtime_error("read past end");
    uint64_t v = 0;
    for (int i = 0; i < n; ++i)
      v |= static_cast<uint64_t>(static_cast<uint8_t>(d[at + static_cast<std::size_t>(i)]))
           << (8 * i);
    return v;
  }
};

struct Field {
  const std::string& s;
  std::size_t p = 0;
  uint64_t le(int n) {
    Reader r(s);  // copy is fine for tests
    const uint64_t v = r.le(p, n);
    p += static_cast<std::size_t>(n);
    return v;
  }
  std::string str() {
    const auto n = static_cast<std::size_t>(le(4));
    if (p + n > s.size()) throw std::runtime_error("string past end");
    std::string v = s.substr(p, n);
    p += n;
    return v;
  }
  bool done() const { return p == s.size(); }
};

inline std::vector<Rec> split_records(const std::string& d, std::size_t from, std::size_t to) {
  std::vector<Rec> out;
  Reader r(d);
  std::size_t p = from;
  while (p < to) {
    const auto op = static_cast<uint8_t>(r.le(p, 1));
    const uint64_t len = r.le(p + 1, 8);
    if (p + 9 + len > to) throw std::runtime_error("record length past its section");
    out.push_back({op, p, d.substr(p + 9, static_cast<std::size_t>(len))});
    p += 9 + static_cast<std::size_t>(len);
  }
  return out;
}

// A chunk's records from its stored bytes: "" as they are, "zstd" a Zstandard frame, "lz4" an
// LZ4 frame; exactly `size` bytes or an exception.
inline std::string spec_decompress(const std::string& compression, const std::string& data,
                                   uint64_t size) {
  if (compression.empty()) {
    if (data.size() != size) throw std::runtime_error("uncompressed chunk size mismatch");
    return data;
  }
  std::string out(static_cast<std::size_t>(size), '\0');
  if (compression == "zstd") {
    const std::size_t n = ZSTD_decompress(out.data(), out.size(), data.data(), data.size());
    if (ZSTD_isError(n) || n != size) throw std::runtime_error("zstd chunk does not decompress");
    return out;
  }
  if (compression == "lz4") {
    LZ4F_dctx* d = nullptr;
    LZ4F_createDecompressionContext(&d, LZ4F_VERSION);
    std::size_t out_n = out.size(), in_n = data.size();
    const std::size_t r = LZ4F_decompress(d, out.data(), &out_n, data.data(), &in_n, nullptr);
    LZ4F_freeDecompressionContext(d);
    if (LZ4F_isError(r) || r != 0 || out_n != size || in_n != data.size())
      throw std::runtime_error("lz4 chunk does not decompress");
    return out;
  }
  throw std::runtime_error("unknown compression " + compression);
}

inline std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

}  // namespace kudaku::recorder::test
