#include "mcap/reader.hpp"

#include <algorithm>
#include <array>
#include <fstream>
#include <iterator>
#include <stdexcept>

namespace kudaku::mcap {

namespace {

[[noreturn]] void fail(const std::string& what, uint64_t at) {
  throw std::runtime_error("MCAP: " + what + " at byte " + std::to_string(at));
}

// Bounded little-endian cursor over [pos, end) of a byte buffer.
struct Cursor {
  const std::vector<uint8_t>& b;
  uint64_t pos;
  uint64_t end;

  void need(uint64_t n) const {
    if (n > end - pos) fail("field past the end of its record", pos);
  }
  uint64_t le(int n) {
    need(static_cast<uint64_t>(n));
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<uint64_t>(b[pos + static_cast<uint64_t>(i)]) << (8 * i);
    pos += static_cast<uint64_t>(n);
    return v;
  }
  uint16_t u16() { return static_cast<uint16_t>(le(2)); }
  uint32_t u32() { return static_cast<uint32_t>(le(4)); }
  uint64_t u64() { return le(8); }
  std::string str() {
    const uint64_t n = u32();
    need(n);
    std::string s(reinterpret_cast<const char*>(b.data() + pos), static_cast<std::size_t>(n));
    pos += n;
    return s;
  }
  std::vector<uint8_t> bytes32() {
    const uint64_t n = u32();
    need(n);
    std::vector<uint8_t> v(b.begin() + static_cast<std::ptrdiff_t>(pos),
                           b.begin() + static_cast<std::ptrdiff_t>(pos + n));
    pos += n;
    return v;
  }
};

struct Parser {
  File& f;
  bool ended = false;

  // Parses the records in [from, to); in_chunk: only Schema/Channel/Message allowed to matter.
  // Returns false if the section ends in a torn record (only allowed at the file's top level).
  bool records(uint64_t from, uint64_t to, bool in_chunk) {
    uint64_t p = from;
    while (p < to && !ended) {
      if (to - p < 9) {
        if (in_chunk) fail("torn record in chunk", p);
        return false;
      }
      Cursor h{f.bytes, p, to};
      const auto op = static_cast<uint8_t>(h.le(1));
      const uint64_t len = h.u64();
      if (len > to - h.pos) {
        if (in_chunk) fail("record longer than its chunk", p);
        return false;
      }
      record(op, h.pos, h.pos + len, in_chunk);
      p = h.pos + len;
    }
    return true;
  }

  void record(uint8_t op, uint64_t from, uint64_t to, bool in_chunk) {
    Cursor c{f.bytes, from, to};
    switch (op) {
      case kHeader:
        if (in_chunk) fail("Header inside a chunk", from);
        f.profile = c.str();
        f.library = c.str();
        break;
      case kSchema: {
        Schema s;
        s.id = c.u16();
        s.name = c.str();
        s.encoding = c.str();
        s.data = c.bytes32();
        f.schemas[s.id] = std::move(s);
        break;
      }
      case kChannel: {
        Channel ch;
        ch.id = c.u16();
        ch.schema_id = c.u16();
        ch.topic = c.str();
        ch.message_encoding = c.str();
        const uint64_t map_len = c.u32();
        c.need(map_len);
        Cursor m{f.bytes, c.pos, c.pos + map_len};
        while (m.pos < m.end) {
          std::string k = m.str();
          ch.metadata[k] = m.str();
        }
        f.channels[ch.id] = std::move(ch);
        break;
      }
      case kMessage: {
        Message m;
        m.channel_id = c.u16();
        m.sequence = c.u32();
        m.log_time = c.u64();
        m.publish_time = c.u64();
        m.data_offset = c.pos;
        m.data_size = to - c.pos;
        f.messages.push_back(m);
        break;
      }
      case kChunk: {
        if (in_chunk) fail("chunk inside a chunk", from);
        (void)c.u64();  // message_start_time
        (void)c.u64();  // message_end_time
        const uint64_t uncompressed_size = c.u64();
        const uint32_t crc = c.u32();
        const std::string compression = c.str();
        const uint64_t records_len = c.u64();
        c.need(records_len);
        if (!compression.empty())
          fail("chunk compression '" + compression + "' is not supported", from);
        if (records_len != uncompressed_size) fail("chunk size mismatch", from);
        if (crc != 0 &&
            crc32({f.bytes.data() + c.pos, static_cast<std::size_t>(records_len)}) != crc)
          fail("chunk CRC mismatch", from);
        records(c.pos, c.pos + records_len, true);
        break;
      }
      case kDataEnd:
      case kFooter:
        if (in_chunk) fail("DataEnd/Footer inside a chunk", from);
        ended = true;  // the summary repeats Schemas and Channels; not needed
        break;
      default:
        break;  // indexes, statistics, attachments, metadata: not needed to read in order
    }
  }
};

}  // namespace


void File::stable_sort_by_log_time() {
  std::stable_sort(messages.begin(), messages.end(),
                   [](const Message& a, const Message& b) { return a.log_time < b.log_time; });
}

File parse(std::vector<uint8_t> bytes) {
  File f;
  f.bytes = std::move(bytes);
  if (f.bytes.size() < sizeof kMagic ||
      !std::equal(std::begin(kMagic), std::end(kMagic), f.bytes.begin()))
    fail("not an MCAP file (bad magic)", 0);
  Parser p{f};
  const bool complete = p.records(sizeof kMagic, f.bytes.size(), false);
  f.truncated = !complete || !p.ended;
  return f;
}

File read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  if (in.bad()) throw std::runtime_error("cannot read " + path);
  try {
    return parse(std::move(bytes));
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
}

}  // namespace kudaku::mcap
