#include "recorder/mcap_writer.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <random>
#include <stdexcept>

#include "mcap/reader.hpp"

namespace kudaku::recorder::mcap {


namespace {

// A session id for the parts of one split recording: random, as hex.
std::string new_session_id() {
  std::random_device rd;
  char s[40];
  std::snprintf(s, sizeof s, "%08x%08x%08x%08x", rd(), rd(), rd(), rd());
  return s;
}

}  // namespace

Writer::Writer(const std::string& path, WriterOptions options)
    : options_(std::move(options)),
      path_(path),
      compressor_(options_.compression, options_.compression_level) {
  if (options_.split_bytes > 0 || options_.split_duration_ns > 0) {
    split_session_ = new_session_id();
    metadata_.push_back({std::string(::kudaku::mcap::kSplitMetadata),
                         {{"session", split_session_}, {"part", "0"}, {"base", path_}}});
  }
  open_part();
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

void Writer::put(std::span<const uint8_t> b) {
  if (b.empty()) return;
  if (std::fwrite(b.data(), 1, b.size(), file_) != b.size())
    throw std::runtime_error(std::string("MCAP write failed: ") + std::strerror(errno));
  if (!in_summary_) data_crc_ = crc32(b, data_crc_);
  offset_ += b.size();
  stats_.file_bytes = closed_bytes_ + offset_;
  files_.back().bytes = offset_;
}

void Writer::put(const Buffer& b) { put(b.span()); }

void Writer::put_record(uint8_t op, const Buffer& content) {
  scratch_.clear();
  scratch_.record(op, content);
  put(scratch_);
}

void Writer::open_part() {
  const bool split = !split_session_.empty();
  const std::string path = split ? ::kudaku::mcap::split_part_path(path_, part_) : path_;
  file_ = std::fopen(path.c_str(), "wb");
  if (file_ == nullptr)
    throw std::runtime_error("cannot create '" + path + "': " + std::strerror(errno));
  files_.push_back({path, 0, 0});
  offset_ = 0;
  data_crc_ = 0;
  in_summary_ = false;
  chunk_indexes_.clear();
  metadata_indexes_.clear();
  part_counts_.clear();
  part_messages_ = start_time_ = end_time_ = 0;

  Buffer b;
  b.raw(kMagic, sizeof kMagic);
  put(b);
  Buffer h;
  h.str(options_.profile);
  h.str(options_.library);
  put_record(kHeader, h);
  if (split) metadata_.front().entries["part"] = std::to_string(part_);
  for (const auto& m : metadata_) write_metadata(m);
  for (const auto& s : schemas_) {
    Buffer c;
    schema_content(c, s);
    put_record(kSchema, c);
  }
  for (const auto& ch : channels_) {
    Buffer c;
    channel_content(c, ch);
    put_record(kChannel, c);
  }
  flush();
}

void Writer::write_metadata(const MetadataInfo& m) {
  Buffer b;
  b.str(m.name);
  Buffer e;
  for (const auto& [k, v] : m.entries) {
    e.str(k);
    e.str(v);
  }
  b.u32(static_cast<uint32_t>(e.size()));
  b.raw(e.data(), e.size());
  const uint64_t at = offset_;
  put_record(kMetadata, b);
  metadata_indexes_.push_back({at, offset_ - at, m.name});
}

void Writer::add_metadata(std::string_view name,
                          const std::map<std::string, std::string>& metadata) {
  metadata_.push_back({std::string(name), metadata});
  write_metadata(metadata_.back());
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
  if (part_messages_ == 0 || log_time < start_time_) start_time_ = log_time;
  if (part_messages_ == 0 || log_time > end_time_) end_time_ = log_time;
  ++part_messages_;
  ++part_counts_[channel_id];
  ++stats_.messages;
  ++channel_counts_[channel_id];
  files_.back().messages = part_messages_;
  if (chunk_.size() >= options_.chunk_size) {
    write_chunk();
    if (split_due()) {
      finish_part();
      ++part_;
      open_part();
    }
  }
}

bool Writer::split_due() const {
  if (split_session_.empty() || part_messages_ == 0) return false;
  if (options_.split_bytes > 0 && offset_ >= options_.split_bytes) return true;
  return options_.split_duration_ns > 0 && end_time_ - start_time_ >= options_.split_duration_ns;
}

void Writer::write_chunk() {
  if (chunk_.size() == 0) return;
  const std::string_view compression = ::kudaku::mcap::record_name(options_.compression);
  std::span<const uint8_t> records = chunk_.span();
  if (options_.compression != Compression::kNone) {
    compressor_.compress(chunk_.span(), compressed_);
    records = compressed_;
  }
  ChunkIndexInfo ci{chunk_start_, chunk_end_, offset_, 0, {}, 0, records.size(), chunk_.size()};
  Buffer b;
  b.u64(chunk_start_);
  b.u64(chunk_end_);
  b.u64(chunk_.size());
  b.u32(crc32(chunk_.span()));
  b.str(compression);
  b.u64(records.size());
  // Header of the record by hand, so the records are not copied once more.
  Buffer head;
  head.u8(kChunk);
  head.u64(b.size() + records.size());
  put(head);
  put(b);
  put(records);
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
  stats_.uncompressed_bytes += chunk_.size();
  chunk_.clear();
  chunk_index_.clear();
}

void Writer::flush() {
  if (file_ == nullptr) return;
  write_chunk();
  if (split_due()) {
    finish_part();
    ++part_;
    open_part();
    return;  // open_part() flushed
  }
  if (std::fflush(file_) != 0)
    throw std::runtime_error(std::string("MCAP flush failed: ") + std::strerror(errno));
}

void Writer::close() {
  if (file_ == nullptr) return;
  write_chunk();
  finish_part();
}

void Writer::finish_part() {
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
    b.u64(part_messages_);
    b.u16(static_cast<uint16_t>(schemas_.size()));
    b.u32(static_cast<uint32_t>(channels_.size()));
    b.u32(0);  // attachments
    b.u32(static_cast<uint32_t>(metadata_indexes_.size()));
    b.u32(static_cast<uint32_t>(chunk_indexes_.size()));
    b.u64(part_messages_ ? start_time_ : 0);
    b.u64(part_messages_ ? end_time_ : 0);
    Buffer m;
    for (const auto& c : channels_) {
      m.u16(c.id);
      auto it = part_counts_.find(c.id);
      m.u64(it == part_counts_.end() ? 0 : it->second);
    }
    b.u32(static_cast<uint32_t>(m.size()));
    b.raw(m.data(), m.size());
    out.record(kStatistics, b);
  }
  end_group();
  begin_group(kMetadataIndex);
  for (const auto& mi : metadata_indexes_) {
    Buffer b;
    b.u64(mi.offset);
    b.u64(mi.length);
    b.str(mi.name);
    out.record(kMetadataIndex, b);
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
    b.str(::kudaku::mcap::record_name(options_.compression));
    b.u64(ci.compressed_size);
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
  closed_bytes_ += offset_;
  offset_ = 0;
  const bool flushed = std::fflush(f) == 0;
  const bool closed = std::fclose(f) == 0;
  if (!flushed || !closed)
    throw std::runtime_error(std::string("MCAP close failed: ") + std::strerror(errno));
}

// ---- recovery ------------------------------------------------------------------------------

RecoverResult recover_mcap(const std::string& in, const std::string& out,
                           WriterOptions options) {
  ::kudaku::mcap::Reader reader(in);  // one file: the parts of a split recording one by one
  const ::kudaku::mcap::FileInfo& info = reader.files().front();
  RecoverResult r;
  r.input_bytes = info.size;
  r.used_bytes = info.complete_bytes;
  r.was_complete = !info.truncated;
  r.chunks = info.chunks;
  options.split_bytes = options.split_duration_ns = 0;  // the recovered file is one file
  Writer w(out, std::move(options));
  if (info.split_part >= 0)
    w.add_metadata(::kudaku::mcap::kSplitMetadata, {{"session", info.split_session},
                                                    {"part", std::to_string(info.split_part)},
                                                    {"base", info.split_base}});
  std::map<uint16_t, uint16_t> schemas, channels;
  auto add_schema = [&](uint16_t id) {
    const auto it = schemas.find(id);
    if (it != schemas.end()) return it->second;
    const auto& s = reader.schemas().at(id);
    ++r.schemas;
    return schemas[id] = w.add_schema(s.name, s.encoding, s.data);
  };
  auto add_channel = [&](uint16_t id) {
    const auto it = channels.find(id);
    if (it != channels.end()) return it->second;
    const auto& c = reader.channel(id);
    const uint16_t schema = c.schema_id == 0 ? 0 : add_schema(c.schema_id);
    ++r.channels;
    return channels[id] = w.add_channel(schema, c.topic, c.message_encoding, c.metadata);
  };
  for (const auto& [id, c] : reader.channels()) add_channel(id);
  ::kudaku::mcap::MessageView m;
  while (reader.next(m)) {
    w.write_message(add_channel(m.channel_id), m.sequence, m.log_time, m.publish_time, m.data);
    ++r.messages;
  }
  w.close();
  return r;
}

}  // namespace kudaku::recorder::mcap
