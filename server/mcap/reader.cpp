#include "mcap/reader.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <tuple>

#include "mcap/compression.hpp"

namespace kudaku::mcap {

namespace {

// The longest record other than a chunk or a message the scan reads into memory (a Schema's
// text, a Channel, a Metadata record); kudaku's are a few tens of KiB.
constexpr uint64_t kMaxSmallRecord = 64ull << 20;
// A chunk header: start, end, uncompressed size (8 each), CRC (4), compression (string), records
// length (8). Compression names longer than this are not any supported one.
constexpr uint64_t kMaxCompressionName = 64;

// Bounded little-endian reads over a span; a field past the end fails with what and where.
struct Cursor {
  std::span<const uint8_t> b;
  std::size_t pos = 0;
  bool ok = true;

  bool has(uint64_t n) const { return ok && n <= b.size() - pos; }
  uint64_t le(int n) {
    if (!has(static_cast<uint64_t>(n))) {
      ok = false;
      return 0;
    }
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<uint64_t>(b[pos + static_cast<std::size_t>(i)]) << (8 * i);
    pos += static_cast<std::size_t>(n);
    return v;
  }
  uint16_t u16() { return static_cast<uint16_t>(le(2)); }
  uint32_t u32() { return static_cast<uint32_t>(le(4)); }
  uint64_t u64() { return le(8); }
  std::span<const uint8_t> bytes(uint64_t n) {
    if (!has(n)) {
      ok = false;
      return {};
    }
    auto s = b.subspan(pos, static_cast<std::size_t>(n));
    pos += static_cast<std::size_t>(n);
    return s;
  }
  std::string str() {
    const auto s = bytes(u32());
    return {reinterpret_cast<const char*>(s.data()), s.size()};
  }
  std::map<std::string, std::string> string_map() {
    std::map<std::string, std::string> m;
    Cursor in{bytes(u32())};
    if (!ok) return m;
    while (in.ok && in.pos < in.b.size()) {
      std::string k = in.str();
      std::string v = in.str();
      if (in.ok) m[std::move(k)] = std::move(v);
    }
    ok = in.ok;
    return m;
  }
};

}  // namespace

struct Reader::File {
  int fd = -1;
  std::map<uint16_t, uint16_t> schema_ids, channel_ids;  // file's id -> session's id
  ~File() {
    if (fd >= 0) ::close(fd);
  }
};

// A chunk (or a message outside chunks) of one file.
struct Reader::ChunkRef {
  uint64_t start_time = 0, end_time = 0;
  uint64_t order = 0;           // file order across the session
  uint64_t offset = 0;          // of the records (chunk) or of the record content (message)
  uint64_t length = 0;          // compressed records / message record content
  uint64_t uncompressed_size = 0;
  uint32_t crc = 0;
  uint32_t file = 0;
  uint8_t compression = 0;      // Compression as a number; single messages: 255
};

struct Reader::Slot {
  std::vector<uint8_t> records;
  uint32_t remaining = 0;  // messages not handed out yet
  uint32_t file = 0;
  bool used = false;
};

struct Reader::Pending {
  uint64_t log_time;
  uint64_t order;  // chunk order << 24 | index in chunk: file order
  uint64_t publish_time;
  uint32_t slot;
  uint32_t offset;  // of the data in the slot's records
  uint32_t size;
  uint32_t sequence;
  uint16_t channel;
};

namespace {

constexpr uint8_t kSingleMessage = 255;

// Where part `part` of the split recording `f` belongs to should be: beside `f`, named from the
// recording's -o name (its kudaku.split "base"); from f's own name when the base is missing.
std::string missing_part_path(const FileInfo& f, unsigned part) {
  if (f.split_base.empty()) return "part " + std::to_string(part) + " beside " + f.path;
  const std::filesystem::path dir = std::filesystem::path(f.path).parent_path();
  const std::string name = std::filesystem::path(f.split_base).filename().string();
  return split_part_path((dir / name).string(), part);
}

void read_at(int fd, uint64_t offset, std::span<uint8_t> out, const std::string& path) {
  std::size_t done = 0;
  while (done < out.size()) {
    const ssize_t n = ::pread(fd, out.data() + done, out.size() - done,
                              static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0)
      throw std::runtime_error(path + ": cannot read at byte " + std::to_string(offset) + ": " +
                               std::strerror(errno));
    if (n == 0)
      throw std::runtime_error(path + ": ends at byte " + std::to_string(offset + done) +
                               " while being read (is it still being written?)");
    done += static_cast<std::size_t>(n);
  }
}

// Min-heap order: the smallest (log_time, order) on top.
struct Later {
  template <typename P>
  bool operator()(const P& a, const P& b) const {
    return std::tie(a.log_time, a.order) > std::tie(b.log_time, b.order);
  }
};

}  // namespace

void Reader::fail(std::size_t file, const std::string& what, uint64_t at) const {
  throw std::runtime_error(files_[file].path + ": MCAP: " + what + " at byte " +
                           std::to_string(at));
}

Reader::Reader(std::vector<std::string> paths) {
  if (paths.empty()) throw std::runtime_error("no MCAP file given");
  // Each file's chunks in file order; session order is decided after all are scanned.
  std::vector<std::vector<ChunkRef>> per_file;
  for (std::size_t i = 0; i < paths.size(); ++i) {
    auto f = std::make_unique<File>();
    FileInfo info;
    info.path = paths[i];
    f->fd = ::open(paths[i].c_str(), O_RDONLY | O_CLOEXEC);
    if (f->fd < 0)
      throw std::runtime_error("cannot open " + paths[i] + ": " + std::strerror(errno));
    struct stat st{};
    if (::fstat(f->fd, &st) != 0 || !S_ISREG(st.st_mode))
      throw std::runtime_error(paths[i] + ": not a regular file");
    info.size = static_cast<uint64_t>(st.st_size);
    open_.push_back(std::move(f));
    files_.push_back(std::move(info));
  }
  // Scanning registers chunks into chunks_ with the file's index; collected per file.
  for (std::size_t i = 0; i < files_.size(); ++i) {
    const std::size_t before = chunks_.size();
    scan(i);
    per_file.emplace_back(chunks_.begin() + static_cast<std::ptrdiff_t>(before), chunks_.end());
    chunks_.resize(before);
  }

  // The order of the files: a split set by part; other files by their first message.
  std::vector<std::size_t> order(files_.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  const bool any_split = std::any_of(files_.begin(), files_.end(),
                                     [](const FileInfo& f) { return f.split_part >= 0; });
  if (any_split) {
    for (const FileInfo& f : files_) {
      if (f.split_part < 0)
        throw std::runtime_error(f.path + " is not a part of a split recording, but " +
                                 files_.front().path + " is: give the parts of one recording");
      if (f.split_session != files_.front().split_session)
        throw std::runtime_error(f.path + " and " + files_.front().path +
                                 " are parts of two different recordings");
    }
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return files_[a].split_part < files_[b].split_part;
    });
    for (std::size_t k = 1; k < order.size(); ++k)
      if (files_[order[k]].split_part == files_[order[k - 1]].split_part)
        throw std::runtime_error(files_[order[k]].path + " and " + files_[order[k - 1]].path +
                                 " are both part " +
                                 std::to_string(files_[order[k]].split_part) +
                                 " of the recording (a recovered copy beside its original?)");
    int expect = 0;
    for (const std::size_t k : order) {
      for (; expect < files_[k].split_part; ++expect)
        warnings_.push_back("part " + std::to_string(expect) + " of the split recording (" +
                            missing_part_path(files_[k], static_cast<unsigned>(expect)) +
                            ") is not among the files");
      expect = files_[k].split_part + 1;
    }
  } else {
    auto first_time = [&](std::size_t i) {
      uint64_t t = UINT64_MAX;
      for (const ChunkRef& c : per_file[i]) t = std::min(t, c.start_time);
      return t;
    };
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return first_time(a) < first_time(b); });
  }
  uint64_t n = 0;
  for (const std::size_t i : order)
    for (ChunkRef c : per_file[i]) {
      c.order = n++;
      chunks_.push_back(c);
    }
  std::sort(chunks_.begin(), chunks_.end(), [](const ChunkRef& a, const ChunkRef& b) {
    return std::tie(a.start_time, a.order) < std::tie(b.start_time, b.order);
  });
  bool first = true;
  for (const ChunkRef& c : chunks_) {
    start_time_ = first ? c.start_time : std::min(start_time_, c.start_time);
    end_time_ = first ? c.end_time : std::max(end_time_, c.end_time);
    first = false;
  }
  for (auto& [id, t] : last_time_)
    if (t == UINT64_MAX) t = end_time_;  // a chunk without index: possibly until the end
}

Reader::~Reader() = default;

bool Reader::truncated() const noexcept {
  return std::any_of(files_.begin(), files_.end(), [](const FileInfo& f) { return f.truncated; });
}

uint64_t Reader::channel_last_time(uint16_t channel_id) const {
  const auto it = last_time_.find(channel_id);
  return it == last_time_.end() ? 0 : it->second;
}

void Reader::register_schema(std::size_t file, std::span<const uint8_t> content, uint64_t at) {
  Cursor c{content};
  Schema s;
  const uint16_t id = c.u16();
  s.name = c.str();
  s.encoding = c.str();
  const auto data = c.bytes(c.u32());
  if (!c.ok) fail(file, "Schema record shorter than its fields", at);
  if (id == 0) fail(file, "Schema with id 0", at);
  s.data.assign(data.begin(), data.end());
  auto& ids = open_[file]->schema_ids;
  if (ids.count(id)) return;  // repeated (the summary's copy, or inside chunks)
  for (const auto& [sid, known] : schemas_)
    if (known.name == s.name && known.encoding == s.encoding && known.data == s.data) {
      ids[id] = sid;
      return;
    }
  s.id = static_cast<uint16_t>(schemas_.size() + 1);
  ids[id] = s.id;
  schemas_[s.id] = std::move(s);
}

void Reader::register_channel(std::size_t file, std::span<const uint8_t> content, uint64_t at) {
  Cursor c{content};
  Channel ch;
  const uint16_t id = c.u16();
  const uint16_t schema = c.u16();
  ch.topic = c.str();
  ch.message_encoding = c.str();
  ch.metadata = c.string_map();
  if (!c.ok) fail(file, "Channel record shorter than its fields", at);
  auto& ids = open_[file]->channel_ids;
  if (ids.count(id)) return;
  if (schema != 0) {
    const auto it = open_[file]->schema_ids.find(schema);
    if (it == open_[file]->schema_ids.end())
      fail(file, "Channel " + ch.topic + " refers to schema " + std::to_string(schema) +
                     ", which no Schema record before it defines",
           at);
    ch.schema_id = it->second;
  }
  for (const auto& [cid, known] : channels_)
    if (known.topic == ch.topic && known.message_encoding == ch.message_encoding &&
        known.schema_id == ch.schema_id) {
      ids[id] = cid;
      return;
    }
  if (channels_.size() >= 0xFFFEu) fail(file, "too many channels", at);
  ch.id = static_cast<uint16_t>(channels_.size() + 1);
  ids[id] = ch.id;
  channels_[ch.id] = std::move(ch);
}

void Reader::scan(std::size_t file) {
  FileInfo& info = files_[file];
  const int fd = open_[file]->fd;
  uint8_t magic[sizeof kMagic];
  if (info.size < sizeof kMagic) fail(file, "not an MCAP file (shorter than its magic)", 0);
  read_at(fd, 0, magic, info.path);
  if (!std::equal(std::begin(kMagic), std::end(kMagic), magic))
    fail(file, "not an MCAP file (bad magic)", 0);

  std::vector<uint8_t> buf;
  uint64_t pos = sizeof kMagic;
  ChunkRef* last_chunk = nullptr;  // the chunk the Message Index records that follow belong to
  bool last_chunk_indexed = true;
  auto finish_chunk = [&] {
    if (last_chunk != nullptr && !last_chunk_indexed) {
      counts_exact_ = false;
      for (const auto& [fid, sid] : open_[file]->channel_ids) last_time_[sid] = UINT64_MAX;
    }
    last_chunk = nullptr;
    last_chunk_indexed = true;
  };
  bool ended = false;
  while (!ended) {
    if (info.size - pos < 9) break;  // torn (or no) record: the file ends here
    uint8_t head[9];
    read_at(fd, pos, head, info.path);
    Cursor h{head};
    const auto op = static_cast<uint8_t>(h.le(1));
    const uint64_t len = h.u64();
    if (len > info.size - pos - 9) break;  // torn record
    const uint64_t at = pos, content = pos + 9;
    auto read_content = [&](uint64_t n) -> std::span<const uint8_t> {
      if (n > kMaxSmallRecord)
        fail(file, "record of " + std::to_string(n) + " bytes (opcode " + std::to_string(op) +
                       ") is larger than " + std::to_string(kMaxSmallRecord),
             at);
      buf.resize(static_cast<std::size_t>(n));
      read_at(fd, content, buf, info.path);
      return buf;
    };
    if (op != kMessageIndex) finish_chunk();
    switch (op) {
      case kHeader: {
        Cursor c{read_content(len)};
        std::string profile = c.str(), library = c.str();
        if (!c.ok) fail(file, "Header record shorter than its fields", at);
        if (file == 0) {
          profile_ = std::move(profile);
          library_ = std::move(library);
        }
        break;
      }
      case kSchema:
        register_schema(file, read_content(len), at);
        break;
      case kChannel:
        register_channel(file, read_content(len), at);
        break;
      case kMetadata: {
        Cursor c{read_content(len)};
        const std::string name = c.str();
        auto meta = c.string_map();
        if (!c.ok) fail(file, "Metadata record shorter than its fields", at);
        if (name == kSplitMetadata) {
          const auto part = meta.find("part");
          char* end = nullptr;
          const long p = part == meta.end() ? -1 : std::strtol(part->second.c_str(), &end, 10);
          if (p < 0 || p > 1'000'000 || end == nullptr || *end != '\0')
            fail(file, "kudaku.split metadata without a valid part number", at);
          info.split_part = static_cast<int>(p);
          info.split_session = meta["session"];
          info.split_base = meta["base"];
        }
        break;
      }
      case kMessage: {
        if (len < 22) fail(file, "Message record shorter than its fields", at);
        uint8_t m[22];
        read_at(fd, content, m, info.path);
        Cursor c{m};
        const uint16_t ch = c.u16();
        (void)c.u32();
        ChunkRef r;
        r.start_time = r.end_time = c.u64();
        r.offset = content;
        r.length = len;
        r.file = static_cast<uint32_t>(file);
        r.compression = kSingleMessage;
        chunks_.push_back(r);
        const auto it = open_[file]->channel_ids.find(ch);
        if (it != open_[file]->channel_ids.end()) {
          ++counts_[it->second];
          last_time_[it->second] = std::max(last_time_[it->second], r.end_time);
        }
        break;
      }
      case kChunk: {
        uint8_t fixed[32];
        if (len < 40) fail(file, "Chunk record shorter than its fields", at);
        read_at(fd, content, fixed, info.path);
        Cursor c{fixed};
        ChunkRef r;
        r.start_time = c.u64();
        r.end_time = c.u64();
        r.uncompressed_size = c.u64();
        r.crc = c.u32();
        const uint32_t name_len = c.u32();
        if (name_len > kMaxCompressionName || 32 + uint64_t{name_len} + 8 > len)
          fail(file, "Chunk record with a compression name of " + std::to_string(name_len) +
                         " bytes",
               at);
        std::vector<uint8_t> rest(name_len + 8u);
        read_at(fd, content + 32, rest, info.path);
        Cursor c2{rest};
        const auto name = c2.bytes(name_len);
        const std::string compression(reinterpret_cast<const char*>(name.data()), name.size());
        const uint64_t records_len = c2.u64();
        if (records_len != len - 32 - name_len - 8)
          fail(file, "Chunk records length " + std::to_string(records_len) +
                         " does not fill its record",
               at);
        const auto kind = compression.empty() ? std::optional(Compression::kNone)
                                              : parse_compression(compression);
        if (!kind || (*kind == Compression::kNone && !compression.empty()))
          fail(file, "chunk compression '" + compression + "' is not supported (zstd, lz4 or none)",
               at);
        if (r.uncompressed_size > kMaxChunkBytes)
          fail(file, "chunk of " + std::to_string(r.uncompressed_size) +
                         " uncompressed bytes (at most " + std::to_string(kMaxChunkBytes) + ")",
               at);
        if (r.start_time > r.end_time) fail(file, "chunk ends before it starts", at);
        r.compression = static_cast<uint8_t>(*kind);
        r.offset = content + 32 + name_len + 8;
        r.length = records_len;
        r.file = static_cast<uint32_t>(file);
        chunks_.push_back(r);
        ++info.chunks;
        last_chunk = &chunks_.back();
        last_chunk_indexed = false;
        break;
      }
      case kMessageIndex: {
        if (len < 6) fail(file, "Message Index record shorter than its fields", at);
        uint8_t m[6];
        read_at(fd, content, m, info.path);
        Cursor c{m};
        const uint16_t ch = c.u16();
        const uint32_t entries = c.u32();
        if (last_chunk == nullptr) break;  // not after a chunk: nothing to attribute it to
        last_chunk_indexed = true;
        const auto it = open_[file]->channel_ids.find(ch);
        if (it == open_[file]->channel_ids.end()) {
          counts_exact_ = false;  // a channel defined inside a chunk
          break;
        }
        counts_[it->second] += entries / 16;
        auto& t = last_time_[it->second];
        if (t != UINT64_MAX) t = std::max(t, last_chunk->end_time);
        break;
      }
      case kDataEnd:
      case kFooter:
        ended = true;
        break;
      default:
        break;  // attachments, indexes and summary records: not needed to read the messages
    }
    pos = content + len;
  }
  finish_chunk();
  info.truncated = !ended;
  info.complete_bytes = ended ? info.size : pos;
}

void Reader::push_message(const ChunkRef& c, uint32_t slot, std::span<const uint8_t> record,
                          uint64_t record_at, uint32_t index) {
  Cursor m{record};
  const uint16_t ch = m.u16();
  const uint32_t seq = m.u32();
  const uint64_t log_time = m.u64();
  const uint64_t publish_time = m.u64();
  if (!m.ok) fail(c.file, "Message record shorter than its fields", record_at);
  const auto it = open_[c.file]->channel_ids.find(ch);
  if (it == open_[c.file]->channel_ids.end())
    fail(c.file, "Message of channel " + std::to_string(ch) + ", which no Channel record defines",
         record_at);
  if (log_time < seek_time_) return;
  const auto base = static_cast<std::size_t>(record.data() - slots_[slot].records.data());
  heap_.push_back({log_time, (c.order << 24) | index, publish_time, slot,
                   static_cast<uint32_t>(base + m.pos), static_cast<uint32_t>(record.size() - m.pos),
                   seq, it->second});
  std::push_heap(heap_.begin(), heap_.end(), Later{});
  ++slots_[slot].remaining;
}

void Reader::load(const ChunkRef& c) {
  uint32_t slot;
  if (!free_slots_.empty()) {
    slot = free_slots_.back();
    free_slots_.pop_back();
  } else {
    slot = static_cast<uint32_t>(slots_.size());
    slots_.emplace_back();
  }
  Slot& s = slots_[slot];
  s.used = true;
  s.remaining = 0;
  s.file = c.file;
  const std::string& path = files_[c.file].path;
  const int fd = open_[c.file]->fd;
  if (c.compression == kSingleMessage) {
    s.records.resize(static_cast<std::size_t>(c.length));
    read_at(fd, c.offset, s.records, path);
    push_message(c, slot, s.records, c.offset - 9, 0);
  } else {
    if (c.compression == static_cast<uint8_t>(Compression::kNone)) {
      if (c.length != c.uncompressed_size)
        fail(c.file, "uncompressed chunk of " + std::to_string(c.length) + " bytes says it holds " +
                         std::to_string(c.uncompressed_size),
             c.offset);
      s.records.resize(static_cast<std::size_t>(c.length));
      read_at(fd, c.offset, s.records, path);
    } else {
      if (c.length > kMaxChunkBytes) fail(c.file, "compressed chunk larger than allowed", c.offset);
      compressed_.resize(static_cast<std::size_t>(c.length));
      read_at(fd, c.offset, compressed_, path);
      try {
        decompress(record_name(static_cast<Compression>(c.compression)), compressed_,
                   c.uncompressed_size, s.records);
      } catch (const std::runtime_error& e) {
        fail(c.file, e.what(), c.offset);
      }
    }
    if (c.crc != 0 && crc32(s.records) != c.crc) fail(c.file, "chunk CRC mismatch", c.offset);
    stats_.bytes_decompressed += s.records.size();
    // The chunk's records: Schema, Channel and Message matter; others are skipped.
    std::span<const uint8_t> all(s.records);
    uint64_t p = 0;
    uint32_t index = 0;
    while (p < all.size()) {
      if (all.size() - p < 9) fail(c.file, "torn record inside a chunk", c.offset);
      Cursor h{all.subspan(static_cast<std::size_t>(p), 9)};
      const auto op = static_cast<uint8_t>(h.le(1));
      const uint64_t len = h.u64();
      if (len > all.size() - p - 9) fail(c.file, "record longer than its chunk", c.offset);
      const auto content = all.subspan(static_cast<std::size_t>(p + 9), static_cast<std::size_t>(len));
      if (op == kMessage) {
        if (index >= (1u << 24)) fail(c.file, "more than 16 million messages in a chunk", c.offset);
        push_message(c, slot, content, c.offset, index++);
      } else if (op == kSchema) {
        register_schema(c.file, content, c.offset);
      } else if (op == kChannel) {
        register_channel(c.file, content, c.offset);
      }
      p += 9 + len;
    }
  }
  ++stats_.chunks_loaded;
  buffered_bytes_ += s.records.size();
  stats_.peak_buffered_bytes = std::max(stats_.peak_buffered_bytes, buffered_bytes_);
  uint64_t held = 0;
  for (const Slot& x : slots_) held += x.used ? 1 : 0;
  stats_.peak_chunks = std::max(stats_.peak_chunks, held);
  if (s.remaining == 0) release(slot);
}

void Reader::release(uint32_t slot) {
  Slot& s = slots_[slot];
  if (!s.used) return;
  buffered_bytes_ -= s.records.size();
  s.used = false;
  // Keep the buffer for the next chunk unless it is unusually large.
  if (s.records.capacity() > (8u << 20)) std::vector<uint8_t>().swap(s.records);
  free_slots_.push_back(slot);
}

bool Reader::next(MessageView& out) {
  if (held_slot_ >= 0) {
    Slot& s = slots_[static_cast<std::size_t>(held_slot_)];
    if (--s.remaining == 0) release(static_cast<uint32_t>(held_slot_));
    held_slot_ = -1;
  }
  // Load every chunk that may hold a message ordered before the earliest one held.
  while (next_chunk_ < chunks_.size() &&
         (heap_.empty() || chunks_[next_chunk_].start_time <= heap_.front().log_time)) {
    const ChunkRef& c = chunks_[next_chunk_++];
    if (c.end_time < seek_time_) continue;
    load(c);
  }
  if (heap_.empty()) return false;
  std::pop_heap(heap_.begin(), heap_.end(), Later{});
  const Pending p = heap_.back();
  heap_.pop_back();
  out.channel_id = p.channel;
  out.sequence = p.sequence;
  out.log_time = p.log_time;
  out.publish_time = p.publish_time;
  out.data = std::span<const uint8_t>(slots_[p.slot].records).subspan(p.offset, p.size);
  out.file = slots_[p.slot].file;
  held_slot_ = p.slot;
  if (stats_.messages > 0 && p.log_time < last_emitted_) ++stats_.out_of_order;
  last_emitted_ = p.log_time;
  ++stats_.messages;
  return true;
}

void Reader::seek(uint64_t log_time) {
  heap_.clear();
  for (uint32_t i = 0; i < slots_.size(); ++i) release(i);
  held_slot_ = -1;
  next_chunk_ = 0;
  seek_time_ = log_time;
  stats_.messages = 0;
}

std::vector<std::string> session_files(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(path, ec)) return {path};
  std::vector<std::string> parts;
  for (unsigned k = 0;; ++k) {
    const std::string p = split_part_path(path, k);
    if (!fs::exists(p, ec)) break;
    parts.push_back(p);
  }
  if (parts.empty()) return {path};
  return parts;
}

std::vector<std::string> session_files(const std::vector<std::string>& paths) {
  std::vector<std::string> out;
  for (const std::string& p : paths)
    for (std::string& f : session_files(p)) out.push_back(std::move(f));
  return out;
}

void File::stable_sort_by_log_time() {
  std::stable_sort(messages.begin(), messages.end(),
                   [](const Message& a, const Message& b) { return a.log_time < b.log_time; });
}

File read_file(const std::string& path) {
  Reader r(session_files(path));
  File f;
  f.schemas = r.schemas();
  f.profile = r.profile();
  f.library = r.library();
  MessageView m;
  while (r.next(m)) {
    f.messages.push_back({m.channel_id, m.sequence, m.log_time, m.publish_time, f.bytes.size(),
                          m.data.size()});
    f.bytes.insert(f.bytes.end(), m.data.begin(), m.data.end());
  }
  f.schemas = r.schemas();  // chunks may define more
  f.channels = r.channels();
  f.truncated = r.truncated();
  return f;
}

}  // namespace kudaku::mcap
