#include "foxglove/cdr_stream.hpp"

#include <bit>

namespace kudaku::foxglove {

static_assert(std::endian::native == std::endian::little,
              "CdrWriter/CdrReader copy little-endian values as they are in memory");

CdrReader::CdrReader(std::span<const std::uint8_t> bytes) : bytes_(bytes) {
  if (bytes.size() < 4)
    fail("shorter than the 4-byte encapsulation header");
  else if (bytes[0] != 0x00 || bytes[1] != 0x01)
    fail("encapsulation " + std::to_string(bytes[0]) + " " + std::to_string(bytes[1]) +
         " is not plain little-endian CDR (00 01)");
}

void CdrReader::fail(const std::string& what) {
  if (error_.empty()) error_ = what + " (at byte " + std::to_string(pos_) + ")";
}

bool CdrReader::take(std::size_t align, std::size_t n, const char* what) {
  if (!ok()) return false;
  const std::size_t body = pos_ - 4;
  const std::size_t start = pos_ + (align - body % align) % align;
  if (start > bytes_.size() || bytes_.size() - start < n) {
    fail(std::string("cut short in ") + what);
    return false;
  }
  pos_ = start;
  return true;
}

std::uint8_t CdrReader::u8() {
  if (!take(1, 1, "an octet")) return 0;
  return bytes_[pos_++];
}

bool CdrReader::boolean() {
  const std::uint8_t v = u8();
  if (v > 1) fail("boolean byte " + std::to_string(v) + " is neither 0 nor 1");
  return v == 1;
}

std::uint32_t CdrReader::u32() {
  if (!take(4, 4, "a 32-bit value")) return 0;
  std::uint32_t v;
  std::memcpy(&v, bytes_.data() + pos_, 4);
  pos_ += 4;
  return v;
}

std::int32_t CdrReader::i32() { return static_cast<std::int32_t>(u32()); }

double CdrReader::f64() {
  if (!take(8, 8, "a double")) return 0;
  double v;
  std::memcpy(&v, bytes_.data() + pos_, 8);
  pos_ += 8;
  return v;
}

std::string CdrReader::string() {
  const std::uint32_t n = u32();
  if (!ok()) return {};
  if (n == 0) {
    fail("string length 0 (a CDR string holds at least its NUL)");
    return {};
  }
  if (!take(1, n, "a string")) return {};
  if (bytes_[pos_ + n - 1] != 0) {
    fail("string not NUL-terminated");
    return {};
  }
  std::string s(reinterpret_cast<const char*>(bytes_.data() + pos_), n - 1);
  pos_ += n;
  return s;
}

std::size_t CdrReader::count(std::size_t min_element_bytes, const char* what) {
  const std::uint32_t n = u32();
  if (!ok()) return 0;
  if (min_element_bytes > 0 && n > (bytes_.size() - pos_) / min_element_bytes) {
    fail(std::string(what) + ": count " + std::to_string(n) + " does not fit in the " +
         std::to_string(bytes_.size() - pos_) + " bytes left");
    return 0;
  }
  return n;
}

std::uint32_t CdrReader::enumeration(std::uint32_t max, const char* what) {
  const std::uint32_t v = u32();
  if (ok() && v > max)
    fail(std::string(what) + " value " + std::to_string(v) + " is not 0.." + std::to_string(max));
  return ok() ? v : 0;
}

}  // namespace kudaku::foxglove
