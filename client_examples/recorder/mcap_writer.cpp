#include "recorder/mcap_writer.hpp"

#include <array>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>

namespace kudaku::recorder::mcap {


Writer::Writer(const std::string& path, WriterOptions options) : options_(std::move(options)) {
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr)
    throw std::runtime_error("cannot create '" + path + "': " + std::strerror(errno));
  Buffer b;
  b.raw(kMagic, sizeof kMagic);
  put(b);
  Buffer h;
  h.str(options_.profile);
  h.str(options_.library);
  put_record(kHeader, h);
  flush();
}

Writer::~Writer() {
  if (file_ == nullptr) return;
  try {
    close();
  } catch (...) {
    // A destructor cannot report it; close() is how callers see write errors.
  }
  if (file_ != nullptr) std::fclose(file_);
}

void Writer::put(const Buffer& b) {
  if (b.size() == 0) return;
  if (std::fwrite(b.data(), 1, b.size(), file_) != b.size())
    throw std::runtime_error(std::string("MCAP write failed: ") + std::strerror(errno));
  if (!in_summary_) data_crc_ = crc32(b.span(), data_crc_);
  offset_ += b.size();
  stats_.file_bytes = offset_;
}

void Writer::put_record(uint8_t op, const Buffer& content) {
  scratch_.clear();
  scratch_.record(op, content);
  put(scratch_);
}

void Writer::schema_content(Buffer& b, const SchemaInfo& s) {
  b.u16(s.id);
  b.str(s.name);
  b.str(s.encoding);
  b.u32(static_cast<uint32_t>(s.data.size()));
  b.raw(s.data.data(), s.data.size());
}

void Writer::channel_content(Buffer& b, const ChannelInfo& c) {
  b.u16(c.id);
  b.u16(c.schema_id);
  b.str(c.topic);
  b.str(c.encoding);
  Buffer m;
  for (const auto& [k, v] : c.metadata) {
    m.str(k);
    m.str(v);
  }
  b.u32(static_cast<uint32_t>(m.size()));
  b.raw(m.data(), m.size());
}

uint16_t Writer::add_schema(std::string_view name, std::string_view encoding,
                            std::span<const uint8_t> data) {
  if (schemas_.size() >= 0xFFFEu) throw std::runtime_error("too many MCAP schemas");
  SchemaInfo s{static_cast<uint16_t>(schemas_.size() + 1), std::string(name),
               std::string(encoding), std::vector<uint8_t>(data.begin(), data.end())};
  Buffer b;
  schema_content(b, s);
  put_record(kSchema, b);
  schemas_.push_back(std::move(s));
  return schemas_.back().id;
}

uint16_t Writer::add_channel(uint16_t schema_id, std::string_view topic,
                             std::string_view message_encoding,
                             const std::map<std::string, std::string>& metadata) {
  if (channels_.size() >= 0xFFFEu) throw std::runtime_error("too many MCAP channels");
  if (schema_id > schemas_.size()) throw std::invalid_argument("unknown MCAP schema id");
  // Ids from 1: some readers treat channel 0 specially.
  ChannelInfo c{static_cast<uint16_t>(channels_.size() + 1), schema_id, std::string(topic),
                std::string(message_encoding), metadata};
  Buffer b;
  channel_content(b, c);
  put_record(kChannel, b);
  channels_.push_back(std::move(c));
  return channels_.back().id;
}

void Writer::write_message(uint16_t channel_id, uint32_t sequence, uint64_t log_time,
                           uint64_t publish_time, std::span<const uint8_t> data) {
  if (channel_id == 0 || channel_id > channels_.size())
    throw std::invalid_argument("unknown MCAP channel id");
  const bool first_in_chunk = chunk_.size() == 0;
  auto& index = chunk_index_[channel_id];
  index.emplace_back(log_time, chunk_.size());
  chunk_.u8(kMessage);
  chunk_.u64(2 + 4 + 8 + 8 + data.size());
  chunk_.u16(channel_id);
  chunk_.u32(sequence);
  chunk_.u64(log_time);
  chunk_.u64(publish_time);
  chunk_.raw(data.data(), data.size());

  if (first_in_chunk || log_time < chunk_start_) chunk_start_ = log_time;
  if (first_in_chunk || log_time > chunk_end_) chunk_end_ = log_time;
  if (stats_.messages == 0 || log_time < start_time_) start_time_ = log_time;
  if (stats_.messages == 0 || log_time > end_time_) end_time_ = log_time;
  ++stats_.messages;
  ++channel_counts_[channel_id];
  if (chunk_.size() >= options_.chunk_size) write_chunk();
}

void Writer::write_chunk() {
  if (chunk_.size() == 0) return;
  ChunkIndexInfo ci{chunk_start_, chunk_end_, offset_, 0, {}, 0, chunk_.size()};
  Buffer b;
  b.u64(chunk_start_);
  b.u64(chunk_end_);
  b.u64(chunk_.size());
  b.u32(crc32(chunk_.span()));
  b.str("");  // uncompressed
  b.u64(chunk_.size());
  // Header of the record by hand, so the records are not copied once more.
  Buffer head;
  head.u8(kChunk);
  head.u64(b.size() + chunk_.size());
  put(head);
  put(b);
  put(chunk_);
  ci.length = offset_ - ci.offset;

  const uint64_t index_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    ci.index_offsets[channel] = offset_;
    Buffer m;
    m.u16(channel);
    m.u32(static_cast<uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) {
      m.u64(t);
      m.u64(off);
    }
    put_record(kMessageIndex, m);
  }
  ci.index_length = offset_ - index_start;
  chunk_indexes_.push_back(std::move(ci));
  ++stats_.chunks;
  chunk_.clear();
  chunk_index_.clear();
}

void Writer::flush() {
  if (file_ == nullptr) return;
  write_chunk();
  if (std::fflush(file_) != 0)
    throw std::runtime_error(std::string("MCAP flush failed: ") + std::strerror(errno));
}

void Writer::close() {
  if (file_ == nullptr) return;
  write_chunk();
  Buffer de;
  de.u32(data_crc_);
  put_record(kDataEnd, de);
  in_summary_ = true;

  // Summary section, grouped by opcode; each group gets a Summary Offset record.
  const uint64_t summary_start = offset_;
  uint32_t summary_crc = 0;
  struct Group {
    uint8_t op;
    uint64_t start, length;
  };
  std::vector<Group> groups;
  Buffer out;  // everything from summary_start, for the CRC and one write
  auto begin_group = [&](uint8_t op) { groups.push_back({op, summary_start + out.size(), 0}); };
  auto end_group = [&] {
    groups.back().length = summary_start + out.size() - groups.back().start;
    if (groups.back().length == 0) groups.pop_back();
  };

  begin_group(kSchema);
  for (const auto& s : schemas_) {
    Buffer b;
    schema_content(b, s);
    out.record(kSchema, b);
  }
  end_group();
  begin_group(kChannel);
  for (const auto& c : channels_) {
    Buffer b;
    channel_content(b, c);
    out.record(kChannel, b);
  }
  end_group();
  begin_group(kStatistics);
  {
    Buffer b;
    b.u64(stats_.messages);
    b.u16(static_cast<uint16_t>(schemas_.size()));
    b.u32(static_cast<uint32_t>(channels_.size()));
    b.u32(0);  // attachments
    b.u32(0);  // metadata
    b.u32(static_cast<uint32_t>(chunk_indexes_.size()));
    b.u64(stats_.messages ? start_time_ : 0);
    b.u64(stats_.messages ? end_time_ : 0);
    Buffer m;
    for (const auto& c : channels_) {
      m.u16(c.id);
      auto it = channel_counts_.find(c.id);
      m.u64(it == channel_counts_.end() ? 0 : it->second);
    }
    b.u32(static_cast<uint32_t>(m.size()));
    b.raw(m.data(), m.size());
    out.record(kStatistics, b);
  }
  end_group();
  begin_group(kChunkIndex);
  for (const auto& ci : chunk_indexes_) {
    Buffer b;
    b.u64(ci.start_time);
    b.u64(ci.end_time);
    b.u64(ci.offset);
    b.u64(ci.length);
    Buffer m;
    for (const auto& [ch, off] : ci.index_offsets) {
      m.u16(ch);
      m.u64(off);
    }
    b.u32(static_cast<uint32_t>(m.size()));
    b.raw(m.data(), m.size());
    b.u64(ci.index_length);
    b.str("");
    b.u64(ci.uncompressed_size);  // compressed_size: uncompressed chunks
    b.u64(ci.uncompressed_size);
    out.record(kChunkIndex, b);
  }
  end_group();

  const uint64_t summary_offset_start = summary_start + out.size();
  for (const auto& g : groups) {
    Buffer b;
    b.u8(g.op);
    b.u64(g.start);
    b.u64(g.length);
    out.record(kSummaryOffset, b);
  }
  // Footer: the CRC covers the summary up to and including summary_offset_start.
  out.u8(kFooter);
  out.u64(8 + 8 + 4);
  out.u64(groups.empty() ? 0 : summary_start);
  out.u64(groups.empty() ? 0 : summary_offset_start);
  summary_crc = crc32(out.span());
  out.u32(summary_crc);
  out.raw(kMagic, sizeof kMagic);
  put(out);

  std::FILE* f = file_;
  file_ = nullptr;
  const bool flushed = std::fflush(f) == 0;
  const bool closed = std::fclose(f) == 0;
  if (!flushed || !closed)
    throw std::runtime_error(std::string("MCAP close failed: ") + std::strerror(errno));
}

// ---- recovery ------------------------------------------------------------------------------

namespace {

struct Cursor {
  const uint8_t* p;
  std::size_t n;
  std::size_t pos = 0;
  bool ok = true;

  bool has(std::size_t k) const { return ok && n - pos >= k; }
  uint64_t le(int bytes) {
    if (!has(static_cast<std::size_t>(bytes))) {
      ok = false;
      return 0;
    }
    uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v |= static_cast<uint64_t>(p[pos + i]) << (8 * i);
    pos += static_cast<std::size_t>(bytes);
    return v;
  }
  std::string_view bytes(std::size_t k) {
    if (!has(k)) {
      ok = false;
      return {};
    }
    std::string_view v(reinterpret_cast<const char*>(p + pos), k);
    pos += k;
    return v;
  }
  std::string_view str() { return bytes(static_cast<std::size_t>(le(4))); }
};

std::span<const uint8_t> as_bytes(std::string_view s) {
  return {reinterpret_cast<const uint8_t*>(s.data()), s.size()};
}

class Recovery {
 public:
  Recovery(Writer& w, RecoverResult& r) : w_(w), r_(r) {}

  // Handles one record; returns false at DataEnd.
  bool record(uint8_t op, std::string_view content) {
    Cursor c{reinterpret_cast<const uint8_t*>(content.data()), content.size()};
    switch (op) {
      case kSchema: {
        const auto id = static_cast<uint16_t>(c.le(2));
        auto name = c.str();
        auto enc = c.str();
        auto data = c.bytes(static_cast<std::size_t>(c.le(4)));
        if (!c.ok || id == 0 || schemas_.count(id)) break;
        schemas_[id] = w_.add_schema(name, enc, as_bytes(data));
        ++r_.schemas;
        break;
      }
      case kChannel: {
        const auto id = static_cast<uint16_t>(c.le(2));
        const auto schema = static_cast<uint16_t>(c.le(2));
        auto topic = c.str();
        auto enc = c.str();
        std::map<std::string, std::string> meta;
        auto mb = c.bytes(static_cast<std::size_t>(c.le(4)));
        Cursor m{reinterpret_cast<const uint8_t*>(mb.data()), mb.size()};
        while (m.ok && m.pos < m.n) {
          auto k = m.str();
          auto v = m.str();
          if (m.ok) meta.emplace(k, v);
        }
        if (!c.ok || channels_.count(id)) break;
        uint16_t new_schema = 0;
        if (schema != 0) {
          auto it = schemas_.find(schema);
          if (it == schemas_.end()) break;  // schema lost: the channel cannot be decoded
          new_schema = it->second;
        }
        channels_[id] = w_.add_channel(new_schema, topic, enc, meta);
        ++r_.channels;
        break;
      }
      case kMessage: {
        const auto ch = static_cast<uint16_t>(c.le(2));
        const auto seq = static_cast<uint32_t>(c.le(4));
        const uint64_t log = c.le(8);
        const uint64_t pub = c.le(8);
        if (!c.ok) break;
        auto it = channels_.find(ch);
        if (it == channels_.end()) break;
        w_.write_message(it->second, seq, log, pub, {c.p + c.pos, c.n - c.pos});
        ++r_.messages;
        break;
      }
      case kChunk: {
        c.le(8);
        c.le(8);
        const uint64_t usize = c.le(8);
        c.le(4);
        auto compression = c.str();
        const uint64_t len = c.le(8);
        auto records = c.bytes(static_cast<std::size_t>(len));
        if (!c.ok || !compression.empty() || usize != len) break;  // compressed: not supported
        ++r_.chunks;
        walk(records);
        break;
      }
      case kDataEnd:
        return false;
      default:
        break;  // indexes and summary are rebuilt by the writer
    }
    return true;
  }

  // Walks a sequence of records; returns the bytes of complete records consumed, and whether
  // it stopped at DataEnd.
  std::pair<std::size_t, bool> walk(std::string_view data) {
    std::size_t pos = 0;
    while (data.size() - pos >= 9) {
      Cursor c{reinterpret_cast<const uint8_t*>(data.data()) + pos, data.size() - pos};
      const auto op = static_cast<uint8_t>(c.le(1));
      const uint64_t len = c.le(8);
      if (len > c.n - c.pos) break;  // truncated record
      if (!record(op, data.substr(pos + 9, static_cast<std::size_t>(len))))
        return {pos + 9 + static_cast<std::size_t>(len), true};
      pos += 9 + static_cast<std::size_t>(len);
    }
    return {pos, false};
  }

 private:
  Writer& w_;
  RecoverResult& r_;
  std::map<uint16_t, uint16_t> schemas_, channels_;
};

}  // namespace

RecoverResult recover_mcap(const std::string& in, const std::string& out) {
  std::ifstream f(in, std::ios::binary);
  if (!f) throw std::runtime_error("cannot open '" + in + "'");
  std::string data((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (data.size() < sizeof kMagic || std::memcmp(data.data(), kMagic, sizeof kMagic) != 0)
    throw std::runtime_error("'" + in + "' is not an MCAP file (no magic)");
  RecoverResult r;
  r.input_bytes = data.size();
  Writer w(out);
  Recovery rec(w, r);
  auto [used, complete] = rec.walk(std::string_view(data).substr(sizeof kMagic));
  r.used_bytes = sizeof kMagic + used;
  r.was_complete = complete;
  w.close();
  return r;
}

}  // namespace kudaku::recorder::mcap
