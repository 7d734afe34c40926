// Plain CDR (XCDR1, little-endian) writing and checked reading, for the Foxglove messages of
// the derived scene channels (docs/foxglove.md). kudaku's own DDS types are encoded by Cyclone;
// these types are not DDS topics, so they are encoded here.
//
// XCDR1 as used here: a 4-byte encapsulation header 00 01 00 00 (plain CDR, little-endian),
// then the members in order, each primitive aligned to its size (8-byte types to 8) counted
// from the end of the header; boolean one byte; enum uint32; string = uint32 length including
// the terminating NUL, the bytes, NUL; sequence = uint32 count, then the elements. No
// delimiter or member headers (the types carry no extensibility annotation).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace kudaku::foxglove {

/// Appends CDR to a byte vector. Construction writes the encapsulation header.
class CdrWriter {
 public:
  explicit CdrWriter(std::vector<std::uint8_t>& out) : out_(out) {
    out_.assign(4, 0);
    out_[1] = 0x01;
  }

  void u8(std::uint8_t v) { out_.push_back(v); }
  void boolean(bool v) { out_.push_back(v ? 1 : 0); }
  void u32(std::uint32_t v) { put(&v, 4); }
  void i32(std::int32_t v) { put(&v, 4); }
  void f64(double v) { put(&v, 8); }
  void string(std::string_view s) {
    u32(static_cast<std::uint32_t>(s.size() + 1));
    out_.insert(out_.end(), s.begin(), s.end());
    out_.push_back(0);
  }
  /// A sequence's element count; the elements follow.
  void count(std::size_t n) { u32(static_cast<std::uint32_t>(n)); }
  /// The bytes of a sequence<uint32> body, `n` values (one copy, no per-element calls).
  void u32_array(const std::uint32_t* v, std::size_t n) {
    align(4);
    const auto* b = reinterpret_cast<const std::uint8_t*>(v);
    out_.insert(out_.end(), b, b + 4 * n);
  }

  std::size_t size() const noexcept { return out_.size(); }

 private:
  void align(std::size_t n) {
    const std::size_t pos = out_.size() - 4;
    out_.resize(out_.size() + (n - pos % n) % n, 0);
  }
  // Little-endian hosts only (static_assert in the .cpp): the value's bytes as they are.
  void put(const void* v, std::size_t n) {
    align(n);
    const auto* b = static_cast<const std::uint8_t*>(v);
    out_.insert(out_.end(), b, b + n);
  }
  std::vector<std::uint8_t>& out_;
};

/// Reads CDR written by CdrWriter (or any little-endian XCDR1 writer) with every length checked
/// against the buffer. The first failure sets error() and makes every later read return zero,
/// so a decoder can read a whole struct and check ok() once.
class CdrReader {
 public:
  /// Checks the encapsulation header (plain CDR little-endian: 00 01).
  explicit CdrReader(std::span<const std::uint8_t> bytes);

  bool ok() const noexcept { return error_.empty(); }
  const std::string& error() const noexcept { return error_; }
  void fail(const std::string& what);
  /// Bytes not read yet.
  std::size_t remaining() const noexcept { return ok() ? bytes_.size() - pos_ : 0; }

  std::uint8_t u8();
  bool boolean();
  std::uint32_t u32();
  std::int32_t i32();
  double f64();
  std::string string();
  /// A sequence count, refused when `min_element_bytes` per element could not fit in what is
  /// left (so a hostile count cannot make the caller allocate gigabytes).
  std::size_t count(std::size_t min_element_bytes, const char* what);
  /// An enum value, refused above `max`.
  std::uint32_t enumeration(std::uint32_t max, const char* what);

 private:
  bool take(std::size_t align, std::size_t n, const char* what);
  std::span<const std::uint8_t> bytes_;
  std::size_t pos_ = 4;
  std::string error_;
};

}  // namespace kudaku::foxglove
