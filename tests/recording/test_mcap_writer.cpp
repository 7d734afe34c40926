// The MCAP writer and recovery, checked against the specification by the tests' own reader.
#include <algorithm>
#include "mini_reader.hpp"
#include "recorder/mcap_writer.hpp"
#include "recorder/recorder.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

namespace kudaku::recorder::test {
namespace {

namespace fs = std::filesystem;

const uint8_t kSpecMagic[8] = {0x89, 0x4D, 0x43, 0x41, 0x50, 0x30, 0x0D, 0x0A};

std::string tmp_path(const std::string& name) {
  fs::create_directories(KUDAKU_TEST_TMP);
  return std::string(KUDAKU_TEST_TMP) + "/" + name;
}

struct Parsed {
  std::map<uint16_t, uint64_t> messages;  // per channel, from the chunks
  std::map<uint16_t, std::string> topics;
  uint64_t stats_messages = 0;
  uint32_t chunk_indexes = 0;
  std::vector<std::string> payloads;      // every message's data, in file order
  std::vector<uint32_t> sequences;        // every message's sequence, in file order
  std::vector<uint64_t> log_times;        // every message's log time, in file order
  std::set<std::string> compressions;     // of the chunks
  std::vector<std::map<std::string, std::string>> metadata;  // the Metadata records' maps
  std::vector<std::string> metadata_names;
  uint64_t uncompressed_bytes = 0;        // the chunks' records
  uint64_t stored_bytes = 0;              // the same as stored (compressed)
  uint64_t data_end = 0;                  // offset of the DataEnd record
};

std::map<std::string, std::string> string_map(Field& f) {
  std::map<std::string, std::string> m;
  const uint64_t n = f.le(4), end = f.p + n;
  while (f.p < end) {
    std::string k = f.str();
    m[k] = f.str();
  }
  return m;
}

// Checks every structural rule of the spec the writer relies on; returns what it found.
Parsed validate(const std::string& d) {
  Parsed out;
  const auto* u = reinterpret_cast<const uint8_t*>(d.data());
  EXPECT_GE(d.size(), 16u + 9 + 9);
  EXPECT_EQ(0, std::memcmp(u, kSpecMagic, 8));
  EXPECT_EQ(0, std::memcmp(u + d.size() - 8, kSpecMagic, 8));
  const auto recs = split_records(d, 8, d.size() - 8);
  EXPECT_FALSE(recs.empty());
  if (recs.empty()) return out;
  EXPECT_EQ(recs.front().op, 0x01);
  {
    Field h{recs.front().body};
    EXPECT_EQ(h.str(), "");
    EXPECT_EQ(h.str(), "kudaku-record");
  }
  EXPECT_EQ(recs.back().op, 0x02);
  const Rec& footer = recs.back();
  EXPECT_EQ(footer.body.size(), 20u);
  Field f{footer.body};
  const uint64_t summary_start = f.le(8), summary_offset_start = f.le(8);
  const auto summary_crc = static_cast<uint32_t>(f.le(4));

  // Data section ends with exactly one DataEnd, whose CRC covers the file up to it.
  std::size_t data_end = 0;
  for (std::size_t i = 0; i < recs.size(); ++i)
    if (recs[i].op == 0x0F) data_end = i;
  EXPECT_GT(data_end, 0u);
  out.data_end = recs[data_end].offset;
  Field de{recs[data_end].body};
  EXPECT_EQ(de.le(4), spec_crc32(u, recs[data_end].offset));
  EXPECT_EQ(summary_start, recs[data_end + 1].offset);
  EXPECT_EQ(summary_crc, spec_crc32(u + summary_start, footer.offset + 9 + 16 - summary_start));

  std::map<uint16_t, std::string> data_channels;
  std::map<uint64_t, const Rec*> by_offset;
  for (const auto& r : recs) by_offset[r.offset] = &r;
  for (std::size_t i = 1; i < data_end; ++i) {
    const Rec& r = recs[i];
    EXPECT_TRUE(r.op == 0x03 || r.op == 0x04 || r.op == 0x06 || r.op == 0x07 || r.op == 0x0C)
        << int(r.op);
    if (r.op == 0x0C) {
      Field m{r.body};
      out.metadata_names.push_back(m.str());
      out.metadata.push_back(string_map(m));
      EXPECT_TRUE(m.done());
    }
    if (r.op == 0x04) {
      Field c{r.body};
      const auto id = static_cast<uint16_t>(c.le(2));
      c.le(2);
      data_channels[id] = c.str();
      EXPECT_EQ(c.str(), "cdr");
    }
    if (r.op == 0x06) {
      Field c{r.body};
      c.le(8);
      c.le(8);
      const uint64_t usize = c.le(8);
      const auto crc = static_cast<uint32_t>(c.le(4));
      const std::string compression = c.str();
      EXPECT_TRUE(compression.empty() || compression == "zstd" || compression == "lz4")
          << compression;
      out.compressions.insert(compression);
      const uint64_t len = c.le(8);
      if (compression.empty()) EXPECT_EQ(len, usize);
      EXPECT_EQ(c.p + len, r.body.size());
      const std::string records = spec_decompress(compression, r.body.substr(c.p), usize);
      out.uncompressed_bytes += records.size();
      out.stored_bytes += len;
      EXPECT_EQ(crc, spec_crc32(reinterpret_cast<const uint8_t*>(records.data()), records.size()));
      for (const auto& m : split_records(records, 0, records.size())) {
        EXPECT_EQ(m.op, 0x05);
        Field mf{m.body};
        const auto ch = static_cast<uint16_t>(mf.le(2));
        EXPECT_TRUE(data_channels.count(ch)) << "message before its channel";
        ++out.messages[ch];
        out.sequences.push_back(static_cast<uint32_t>(mf.le(4)));
        out.log_times.push_back(mf.le(8));
        out.payloads.push_back(m.body.substr(2 + 4 + 8 + 8));
      }
    }
  }

  // Summary: groups by opcode, as the Summary Offset records say.
  std::size_t first_offset_rec = 0;
  for (std::size_t i = data_end + 1; i + 1 < recs.size(); ++i) {
    if (recs[i].op == 0x0E) {
      if (first_offset_rec == 0) first_offset_rec = i;
      Field so{recs[i].body};
      const auto op = static_cast<uint8_t>(so.le(1));
      const uint64_t start = so.le(8), length = so.le(8);
      EXPECT_TRUE(by_offset.count(start));
      for (auto it = by_offset.find(start); it != by_offset.end() && it->first < start + length;
           ++it) {
        EXPECT_EQ(it->second->op, op);
        EXPECT_LE(it->first + 9 + it->second->body.size(), start + length);
      }
      continue;
    }
    EXPECT_EQ(first_offset_rec, 0u) << "summary record after the summary offsets";
    const Rec& r = recs[i];
    if (r.op == 0x04) {
      Field c{r.body};
      const auto id = static_cast<uint16_t>(c.le(2));
      c.le(2);
      out.topics[id] = c.str();
    } else if (r.op == 0x0B) {
      Field s{r.body};
      out.stats_messages = s.le(8);
      s.le(2);
      EXPECT_EQ(s.le(4), data_channels.size());
      s.le(4);
      EXPECT_EQ(s.le(4), out.metadata.size()) << "metadata_count";
      s.le(4);
      s.le(8);
      s.le(8);
      const uint64_t n = s.le(4);
      EXPECT_EQ(n % 10, 0u);
      std::map<uint16_t, uint64_t> counts;
      for (uint64_t k = 0; k < n / 10; ++k) {
        const auto ch = static_cast<uint16_t>(s.le(2));
        counts[ch] = s.le(8);
      }
      for (const auto& [ch, c] : out.messages) EXPECT_EQ(counts[ch], c);
    } else if (r.op == 0x0D) {
      Field mi{r.body};
      const uint64_t off = mi.le(8), len = mi.le(8);
      EXPECT_TRUE(by_offset.count(off));
      if (!by_offset.count(off)) continue;
      EXPECT_EQ(by_offset[off]->op, 0x0C);
      EXPECT_EQ(len, 9 + by_offset[off]->body.size());
      Field named{by_offset[off]->body};
      EXPECT_EQ(mi.str(), named.str());
    } else if (r.op == 0x08) {
      ++out.chunk_indexes;
      Field ci{r.body};
      ci.le(8);
      ci.le(8);
      const uint64_t chunk_off = ci.le(8), chunk_len = ci.le(8);
      EXPECT_TRUE(by_offset.count(chunk_off));
      if (!by_offset.count(chunk_off)) continue;
      const Rec& chunk = *by_offset[chunk_off];
      EXPECT_EQ(chunk.op, 0x06);
      EXPECT_EQ(chunk_len, 9 + chunk.body.size());
      const uint64_t n = ci.le(4);
      Field chunk_f{chunk.body};
      chunk_f.le(8 * 2);
      const uint64_t usize = chunk_f.le(8);
      chunk_f.le(4);
      const std::string compression = chunk_f.str();
      const uint64_t stored = chunk_f.le(8);
      const std::string records =
          spec_decompress(compression, chunk.body.substr(chunk_f.p), usize);
      for (uint64_t k = 0; k < n / 10; ++k) {
        const auto ch = static_cast<uint16_t>(ci.le(2));
        const uint64_t idx_off = ci.le(8);
        EXPECT_TRUE(by_offset.count(idx_off));
        if (!by_offset.count(idx_off)) continue;
        const Rec& mi = *by_offset[idx_off];
        EXPECT_EQ(mi.op, 0x07);
        Field mf{mi.body};
        EXPECT_EQ(mf.le(2), ch);
        const uint64_t bytes = mf.le(4);
        for (uint64_t e = 0; e < bytes / 16; ++e) {
          const uint64_t t = mf.le(8), off = mf.le(8);
          Reader rr(records);
          EXPECT_EQ(rr.le(off, 1), 0x05u);
          EXPECT_EQ(rr.le(off + 9, 2), ch);
          EXPECT_EQ(rr.le(off + 9 + 6, 8), t);
        }
      }
      uint64_t index_bytes = 0;
      for (auto it = by_offset.find(chunk_off + chunk_len);
           it != by_offset.end() && it->second->op == 0x07; ++it)
        index_bytes += 9 + it->second->body.size();
      EXPECT_EQ(ci.le(8), index_bytes) << "message_index_length";
      EXPECT_EQ(ci.str(), compression);
      EXPECT_EQ(ci.le(8), stored) << "compressed_size";
      EXPECT_EQ(ci.le(8), usize) << "uncompressed_size";
    }
  }
  EXPECT_GT(first_offset_rec, 0u);
  if (first_offset_rec) {
    EXPECT_EQ(summary_offset_start, recs[first_offset_rec].offset);
  }
  return out;
}

std::vector<uint8_t> payload(int i) {
  std::vector<uint8_t> p(16 + i % 40);
  for (std::size_t k = 0; k < p.size(); ++k) p[k] = static_cast<uint8_t>(i + static_cast<int>(k));
  return p;
}

std::string write_sample_file(const std::string& path, int messages, std::size_t chunk_size,
                              mcap::WriterOptions o = {}) {
  o.chunk_size = chunk_size;
  mcap::Writer w(path, o);
  const std::string idl(kudaku_idl_text());
  const std::span<const uint8_t> idl_bytes(reinterpret_cast<const uint8_t*>(idl.data()),
                                           idl.size());
  const uint16_t s1 = w.add_schema("kudaku::ToolCommand", "omgidl", idl_bytes);
  const uint16_t s2 = w.add_schema("kudaku::SimStatus", "omgidl", idl_bytes);
  const uint16_t c1 = w.add_channel(s1, "kudaku/ToolCommand", "cdr");
  const uint16_t c2 = w.add_channel(s2, "kudaku/SimStatus", "cdr", {{"k", "v"}});
  const uint16_t c3 = w.add_channel(s2, "kudaku/Other", "cdr");
  for (int i = 0; i < messages; ++i) {
    const uint16_t ch = i % 3 == 0 ? c1 : (i % 3 == 1 ? c2 : c3);
    w.write_message(ch, static_cast<uint32_t>(i), 1000 + static_cast<uint64_t>(i),
                    500 + static_cast<uint64_t>(i), payload(i));
    if (i % 250 == 249) w.flush();
  }
  w.close();
  return read_file(path);
}

TEST(McapWriter, EmptyFileIsValid) {
  const std::string path = tmp_path("empty.mcap");
  { mcap::Writer w(path); }
  const Parsed p = validate(read_file(path));
  EXPECT_EQ(p.stats_messages, 0u);
  EXPECT_EQ(p.chunk_indexes, 0u);
}

TEST(McapWriter, ChunkedFileFollowsTheSpec) {
  for (const auto c : {mcap::Compression::kNone, mcap::Compression::kZstd, mcap::Compression::kLz4}) {
  SCOPED_TRACE(std::string(::kudaku::mcap::option_name(c)));
  mcap::WriterOptions o;
  o.compression = c;
  const std::string d = write_sample_file(tmp_path("sample.mcap"), 1000, 4096, o);
  const Parsed p = validate(d);
  EXPECT_EQ(p.compressions, std::set<std::string>{std::string(::kudaku::mcap::record_name(c))});
  if (c != mcap::Compression::kNone)
    EXPECT_LT(p.stored_bytes * 2, p.uncompressed_bytes) << "compressed";
  EXPECT_EQ(p.stats_messages, 1000u);
  EXPECT_GT(p.chunk_indexes, 5u);
  EXPECT_EQ(p.messages.at(1), 334u);
  EXPECT_EQ(p.messages.at(2), 333u);
  EXPECT_EQ(p.messages.at(3), 333u);
  EXPECT_EQ(p.topics.at(2), "kudaku/SimStatus");
  ASSERT_EQ(p.payloads.size(), 1000u);
  for (int i = 0; i < 1000; ++i) {
    const auto want = payload(i);
    EXPECT_EQ(p.payloads[static_cast<std::size_t>(i)], std::string(want.begin(), want.end()));
  }
  }
}

// Split by size: numbered files, each valid on its own (summary, index, CRCs), with the same
// schemas and channels, the kudaku.split metadata (one session, parts 0, 1, ...), and together
// every message once, in order, sequences going on across parts.
TEST(McapWriter, SplitBySizeWritesCompleteNumberedFiles) {
  const std::string base = tmp_path("split-size.mcap");
  for (unsigned k = 0; k < 64; ++k) fs::remove(::kudaku::mcap::split_part_path(base, k));
  mcap::WriterOptions o;
  o.compression = mcap::Compression::kNone;
  o.split_bytes = 96 << 10;
  write_sample_file(base, 6000, 2048, o);
  EXPECT_FALSE(fs::exists(base));
  std::vector<std::string> payloads;
  std::vector<uint32_t> sequences;
  std::string session;
  unsigned parts = 0;
  for (;; ++parts) {
    const std::string part = ::kudaku::mcap::split_part_path(base, parts);
    if (!fs::exists(part)) break;
    SCOPED_TRACE(part);
    const std::string d = read_file(part);
    const Parsed p = validate(d);
    EXPECT_EQ(p.topics.size(), 3u);
    ASSERT_EQ(p.metadata.size(), 1u);
    EXPECT_EQ(p.metadata_names[0], "kudaku.split");
    EXPECT_EQ(p.metadata[0].at("part"), std::to_string(parts));
    EXPECT_EQ(p.metadata[0].at("base"), base);
    if (parts == 0) session = p.metadata[0].at("session");
    EXPECT_EQ(p.metadata[0].at("session"), session);
    EXPECT_GE(session.size(), 16u);
    EXPECT_EQ(p.stats_messages, p.payloads.size());
    // A part ends at the first chunk boundary past the size: its data section is less than a
    // chunk and its message indexes beyond it.
    EXPECT_LT(p.data_end, (96u << 10) + 2048 + 1024) << p.data_end;
    payloads.insert(payloads.end(), p.payloads.begin(), p.payloads.end());
    sequences.insert(sequences.end(), p.sequences.begin(), p.sequences.end());
  }
  EXPECT_GE(parts, 4u);
  ASSERT_EQ(payloads.size(), 6000u);
  for (int i = 0; i < 6000; ++i) {
    const auto want = payload(i);
    EXPECT_EQ(payloads[static_cast<std::size_t>(i)], std::string(want.begin(), want.end()));
    EXPECT_EQ(sequences[static_cast<std::size_t>(i)], static_cast<uint32_t>(i));
  }
}

// Split by duration: each part spans less than the duration (plus one chunk) of log time.
TEST(McapWriter, SplitByDurationWritesCompleteNumberedFiles) {
  const std::string base = tmp_path("split-time.mcap");
  for (unsigned k = 0; k < 64; ++k) fs::remove(::kudaku::mcap::split_part_path(base, k));
  mcap::WriterOptions o;
  o.split_duration_ns = 200;  // log times of the sample advance 1 per message
  o.chunk_size = 512;
  write_sample_file(base, 1000, 512, o);
  unsigned parts = 0;
  uint64_t messages = 0;
  for (;; ++parts) {
    const std::string part = ::kudaku::mcap::split_part_path(base, parts);
    if (!fs::exists(part)) break;
    const Parsed p = validate(read_file(part));
    ASSERT_FALSE(p.log_times.empty());
    EXPECT_LT(p.log_times.back() - p.log_times.front(), 200u + 20u) << part;
    messages += p.payloads.size();
  }
  EXPECT_GE(parts, 4u);
  EXPECT_EQ(messages, 1000u);
}

TEST(McapWriter, EmbeddedIdlIsTheContract) {
  const std::string idl(kudaku_idl_text());
  EXPECT_EQ(idl, read_file(KUDAKU_IDL_PATH));
  EXPECT_NE(idl.find("struct BodyState"), std::string::npos);
}

TEST(McapWriter, TopicPatterns) {
  EXPECT_TRUE(topic_selected({}, "kudaku/BodyState"));
  EXPECT_TRUE(topic_selected({"kudaku/Tool*"}, "kudaku/ToolFeedback"));
  EXPECT_TRUE(topic_selected({"Sim*"}, "kudaku/SimStatus"));
  EXPECT_FALSE(topic_selected({"Sim*"}, "kudaku/BodyState"));
  EXPECT_TRUE(topic_selected({"x", "BodyState"}, "kudaku/BodyState"));
  // Every topic the contract names is recorded by default, and nothing else.
  const std::string idl = read_file(KUDAKU_IDL_PATH);
  std::vector<std::string> declared;
  for (std::size_t at = idl.find("const string TOPIC_"); at != std::string::npos;
       at = idl.find("const string TOPIC_", at + 1)) {
    const std::size_t q = idl.find('"', at);
    declared.push_back(idl.substr(q + 1, idl.find('"', q + 1) - q - 1));
  }
  std::vector<std::string> names = all_topic_names();
  std::sort(names.begin(), names.end());
  std::sort(declared.begin(), declared.end());
  EXPECT_EQ(names, declared);
  EXPECT_EQ(declared.size(), 13u);
}

// A file cut anywhere (as by kill -9 after some flushes) recovers to a valid file holding
// exactly the messages of the chunks that were complete before the cut.
TEST(McapRecover, TruncatedFilesKeepEveryCompleteChunk) {
  const std::string full_path = tmp_path("full.mcap");
  const std::string d = write_sample_file(full_path, 1000, 1 << 20);  // chunk per flush (250)
  const auto recs = split_records(d, 8, d.size() - 8);
  std::vector<uint64_t> chunk_ends;
  for (const auto& r : recs)
    if (r.op == 0x06) chunk_ends.push_back(r.offset + 9 + r.body.size());
  ASSERT_EQ(chunk_ends.size(), 4u);

  for (uint64_t cut : {uint64_t{9}, chunk_ends[0] - 1, chunk_ends[0] + 3, chunk_ends[2] + 40,
                       static_cast<uint64_t>(d.size() - 30), static_cast<uint64_t>(d.size())}) {
    SCOPED_TRACE("cut at " + std::to_string(cut));
    const std::string cut_path = tmp_path("cut.mcap"), out_path = tmp_path("recovered.mcap");
    std::ofstream(cut_path, std::ios::binary).write(d.data(), static_cast<std::streamsize>(cut));
    const auto r = mcap::recover_mcap(cut_path, out_path);
    uint64_t want = 0;
    for (uint64_t e : chunk_ends)
      if (e <= cut) want += 250;
    EXPECT_EQ(r.messages, want);
    const Parsed p = validate(read_file(out_path));
    EXPECT_EQ(p.stats_messages, want);
    if (cut > chunk_ends[0]) {
      EXPECT_EQ(p.topics.size(), 3u);
    }
  }
}

// The same for compressed chunks, and a part of a split recording stays one.
TEST(McapRecover, CompressedAndSplitFilesRecover) {
  const std::string base = tmp_path("recover-split.mcap");
  for (unsigned k = 0; k < 64; ++k) fs::remove(::kudaku::mcap::split_part_path(base, k));
  mcap::WriterOptions o;
  o.compression = mcap::Compression::kZstd;
  o.split_bytes = 1 << 20;
  write_sample_file(base, 1000, 1 << 20, o);
  const std::string part = ::kudaku::mcap::split_part_path(base, 0);
  const std::string d = read_file(part);
  const auto recs = split_records(d, 8, d.size() - 8);
  std::vector<uint64_t> chunk_ends;
  for (const auto& r : recs)
    if (r.op == 0x06) chunk_ends.push_back(r.offset + 9 + r.body.size());
  ASSERT_EQ(chunk_ends.size(), 4u);
  for (uint64_t cut : {chunk_ends[1] + 5, chunk_ends[3] - 7, static_cast<uint64_t>(d.size())}) {
    SCOPED_TRACE("cut at " + std::to_string(cut));
    const std::string cut_path = tmp_path("cut-z.mcap"), out_path = tmp_path("recovered-z.mcap");
    std::ofstream(cut_path, std::ios::binary).write(d.data(), static_cast<std::streamsize>(cut));
    const auto r = mcap::recover_mcap(cut_path, out_path);
    uint64_t want = 0;
    for (uint64_t e : chunk_ends)
      if (e <= cut) want += 250;
    EXPECT_EQ(r.messages, want);
    EXPECT_EQ(r.was_complete, cut == d.size());
    const Parsed p = validate(read_file(out_path));
    EXPECT_EQ(p.stats_messages, want);
    EXPECT_EQ(p.compressions, std::set<std::string>{"zstd"});
    ASSERT_EQ(p.metadata.size(), 1u);
    EXPECT_EQ(p.metadata[0].at("part"), "0");
    EXPECT_EQ(p.metadata[0].at("base"), base);
  }
}

TEST(McapRecover, RejectsNonMcap) {
  const std::string path = tmp_path("not.mcap");
  std::ofstream(path) << "hello";
  EXPECT_THROW(mcap::recover_mcap(path, tmp_path("x.mcap")), std::runtime_error);
}

}  // namespace
}  // namespace kudaku::recorder::test
