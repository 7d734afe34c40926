// kudaku_mcap's streaming reader against files written by the recorder's MCAP writer: every
// record read back, uncompressed, zstd and lz4 chunks, chunks across flushes, files cut short
// (truncated, complete prefix), log-time order across chunks that overlap in time, the parts of
// a split recording read as one session, memory that does not grow with the file, seek(), and
// the errors (not MCAP, a damaged chunk, hostile sizes, an unknown compression).
#include "mcap/compression.hpp"
#include "mcap/reader.hpp"
#include "recorder/mcap_writer.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
namespace mcap = kudaku::mcap;
namespace wr = kudaku::recorder::mcap;

std::string tmp_path(const std::string& name) {
  fs::create_directories(KUDAKU_TEST_TMP);
  return std::string(KUDAKU_TEST_TMP) + "/" + name;
}

std::vector<uint8_t> payload(int i) {
  std::vector<uint8_t> d = {0x00, 0x01, 0x00, 0x00};
  for (int k = 0; k <= i % 17; ++k) d.push_back(static_cast<uint8_t>(i * 31 + k));
  return d;
}

constexpr int kMessages = 300;

// Two channels; messages alternate; a small chunk size and a flush every 50 messages.
std::string write_sample(const std::string& name, mcap::Compression c = mcap::Compression::kNone,
                         int messages = kMessages) {
  const std::string path = tmp_path(name);
  wr::WriterOptions o;
  o.chunk_size = 512;
  o.compression = c;
  wr::Writer w(path, o);
  const std::vector<uint8_t> idl = {'m', 'o', 'd', 'u', 'l', 'e'};
  const uint16_t s1 = w.add_schema("kudaku::ToolCommand", "omgidl", idl);
  const uint16_t s2 = w.add_schema("kudaku::SimStatus", "omgidl", idl);
  const uint16_t c1 = w.add_channel(s1, "kudaku/ToolCommand", "cdr", {{"k", "v"}});
  const uint16_t c2 = w.add_channel(s2, "kudaku/SimStatus", "cdr");
  for (int i = 0; i < messages; ++i) {
    w.write_message(i % 2 ? c2 : c1, static_cast<uint32_t>(i / 2 + 1),
                    1'000'000'000ull + static_cast<uint64_t>(i) * 1000,
                    2'000'000'000ull + static_cast<uint64_t>(i), payload(i));
    if (i % 50 == 49) w.flush();
  }
  w.close();
  return path;
}

std::vector<uint8_t> bytes_of(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

std::string write_bytes(const std::string& name, const std::vector<uint8_t>& b) {
  const std::string path = tmp_path(name);
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(b.data()),
                                               static_cast<std::streamsize>(b.size()));
  return path;
}

void expect_sample(const mcap::File& f, int messages = kMessages) {
  ASSERT_EQ(f.messages.size(), static_cast<std::size_t>(messages));
  for (int i = 0; i < messages; ++i) {
    const auto& m = f.messages[static_cast<std::size_t>(i)];
    EXPECT_EQ(f.channel(m).topic, i % 2 ? "kudaku/SimStatus" : "kudaku/ToolCommand");
    EXPECT_EQ(m.sequence, static_cast<uint32_t>(i / 2 + 1));
    EXPECT_EQ(m.log_time, 1'000'000'000ull + static_cast<uint64_t>(i) * 1000);
    EXPECT_EQ(m.publish_time, 2'000'000'000ull + static_cast<uint64_t>(i));
    const auto d = f.data(m);
    ASSERT_EQ(std::vector<uint8_t>(d.begin(), d.end()), payload(i)) << i;
  }
}

TEST(McapReader, ReadsEveryRecordOfAWriterFile) {
  const auto f = mcap::read_file(write_sample("reader-full.mcap"));
  EXPECT_FALSE(f.truncated);
  EXPECT_EQ(f.library, "kudaku-record");
  ASSERT_EQ(f.schemas.size(), 2u);
  ASSERT_EQ(f.channels.size(), 2u);
  EXPECT_EQ(f.schemas.at(1).name, "kudaku::ToolCommand");
  EXPECT_EQ(f.schemas.at(1).encoding, "omgidl");
  EXPECT_EQ(f.schemas.at(1).data.size(), 6u);
  EXPECT_EQ(f.channels.at(1).topic, "kudaku/ToolCommand");
  EXPECT_EQ(f.channels.at(1).message_encoding, "cdr");
  EXPECT_EQ(f.channels.at(1).metadata.at("k"), "v");
  EXPECT_EQ(f.channels.at(2).schema_id, 2);
  expect_sample(f);
}

TEST(McapReader, ReadsZstdAndLz4Chunks) {
  for (const auto c : {mcap::Compression::kZstd, mcap::Compression::kLz4}) {
    const std::string path =
        write_sample("reader-" + std::string(mcap::option_name(c)) + ".mcap", c);
    // The chunks really are compressed: the name is in the file.
    const auto raw = bytes_of(path);
    const std::string name(mcap::record_name(c));
    EXPECT_NE(std::search(raw.begin(), raw.end(), name.begin(), name.end()), raw.end());
    const auto f = mcap::read_file(path);
    EXPECT_FALSE(f.truncated);
    expect_sample(f);
    mcap::Reader r(path);
    EXPECT_TRUE(r.message_counts_exact());
    EXPECT_EQ(r.message_counts().at(1), static_cast<uint64_t>(kMessages / 2));
    EXPECT_EQ(r.start_time(), 1'000'000'000ull);
    EXPECT_EQ(r.end_time(), 1'000'000'000ull + (kMessages - 1) * 1000ull);
  }
}

TEST(McapReader, CompressionRoundTripsAndRefusesDamage) {
  std::vector<uint8_t> in(100'000);
  for (std::size_t i = 0; i < in.size(); ++i) in[i] = static_cast<uint8_t>((i * 7) % 251);
  for (const auto c : {mcap::Compression::kZstd, mcap::Compression::kLz4}) {
    mcap::Compressor z(c);
    std::vector<uint8_t> packed, out;
    z.compress(in, packed);
    EXPECT_LT(packed.size(), in.size() / 4) << mcap::option_name(c);
    mcap::decompress(mcap::record_name(c), packed, in.size(), out);
    EXPECT_EQ(out, in);
    // A wrong size, a cut and a flipped byte are errors, never a short or wrong result.
    EXPECT_THROW(mcap::decompress(mcap::record_name(c), packed, in.size() + 1, out),
                 std::runtime_error);
    EXPECT_THROW(mcap::decompress(mcap::record_name(c), packed, in.size() - 1, out),
                 std::runtime_error);
    const std::vector<uint8_t> cut(packed.begin(), packed.end() - 5);
    EXPECT_THROW(mcap::decompress(mcap::record_name(c), cut, in.size(), out), std::runtime_error);
  }
  std::vector<uint8_t> out;
  EXPECT_THROW(mcap::decompress("bz2", in, in.size(), out), std::runtime_error);
  EXPECT_THROW(mcap::decompress("", in, mcap::kMaxChunkBytes + 1, out), std::runtime_error);
  EXPECT_THROW(mcap::Compressor(mcap::Compression::kZstd, 99), std::invalid_argument);
}

TEST(McapReader, ACutFileIsReadUpToItsLastCompleteRecord) {
  for (const auto c : {mcap::Compression::kNone, mcap::Compression::kZstd}) {
    const auto full = bytes_of(write_sample("reader-cut-full.mcap", c));
    std::size_t previous = 0, truncated = 0;
    for (std::size_t cut = 8; cut < full.size(); cut += full.size() / 23) {
      const std::string path = write_bytes(
          "reader-cut.mcap",
          std::vector<uint8_t>(full.begin(), full.begin() + static_cast<std::ptrdiff_t>(cut)));
      const auto f = mcap::read_file(path);
      // Cut in the summary (after DataEnd): the data section is complete, nothing is missing.
      if (f.truncated)
        ++truncated;
      else
        EXPECT_EQ(f.messages.size(), static_cast<std::size_t>(kMessages)) << cut;
      EXPECT_GE(f.messages.size(), previous) << cut;
      previous = f.messages.size();
      for (std::size_t i = 0; i < f.messages.size(); ++i) {
        const auto d = f.data(f.messages[i]);
        EXPECT_EQ(std::vector<uint8_t>(d.begin(), d.end()), payload(static_cast<int>(i)));
      }
    }
    EXPECT_GT(previous, 0u);
    EXPECT_GT(truncated, 10u);
  }
}

TEST(McapReader, RejectsNonMcapAndDamagedChunks) {
  EXPECT_THROW(mcap::Reader(write_bytes("junk.mcap", {'n', 'o', 't', ' ', 'm', 'c', 'a', 'p', 0})),
               std::runtime_error);
  EXPECT_THROW(mcap::read_file(tmp_path("does-not-exist.mcap")), std::runtime_error);
  for (const auto c : {mcap::Compression::kNone, mcap::Compression::kZstd}) {
    auto bytes = bytes_of(write_sample("reader-damaged.mcap", c));
    // Flip a byte in the middle of the first chunk's records: its CRC (or its compressed
    // stream) no longer holds; reading it is an error naming the file, never wrong data.
    std::size_t p = 8;  // walk the records to the first chunk
    while (p + 9 <= bytes.size() && bytes[p] != mcap::kChunk) {
      uint64_t len = 0;
      for (int k = 0; k < 8; ++k) len |= uint64_t{bytes[p + 1 + static_cast<std::size_t>(k)]} << (8 * k);
      p += 9 + static_cast<std::size_t>(len);
    }
    ASSERT_LT(p + 9 + 44 + 30, bytes.size());
    bytes[p + 9 + 44 + 30] ^= 0xFF;
    const std::string path = write_bytes("reader-damaged-copy.mcap", bytes);
    mcap::Reader r(path);
    mcap::MessageView m;
    try {
      while (r.next(m)) {
      }
      ADD_FAILURE() << "a damaged chunk was read";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
}

// Hand-made records: a chunk whose header claims far more than a chunk may hold, and one with a
// compression no reader here knows, are refused when the file is opened.
std::vector<uint8_t> file_with_chunk(uint64_t uncompressed_size, const std::string& compression) {
  wr::Buffer b;
  b.raw(mcap::kMagic, 8);
  wr::Buffer h;
  h.str("");
  h.str("test");
  b.record(mcap::kHeader, h);
  wr::Buffer c;
  c.u64(1);
  c.u64(2);
  c.u64(uncompressed_size);
  c.u32(0);
  c.str(compression);
  c.u64(4);
  c.u32(0);
  b.record(mcap::kChunk, c);
  return {b.data(), b.data() + b.size()};
}

TEST(McapReader, RefusesHostileChunkHeaders) {
  EXPECT_THROW(mcap::Reader(write_bytes("huge.mcap", file_with_chunk(1ull << 40, ""))),
               std::runtime_error);
  try {
    mcap::Reader r(write_bytes("bz2.mcap", file_with_chunk(4, "bz2")));
    ADD_FAILURE() << "an unknown compression was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("'bz2' is not supported"), std::string::npos) << e.what();
  }
  // A chunk that says 4 uncompressed bytes but holds 4 bytes that are not a record.
  mcap::Reader r(write_bytes("torn-inside.mcap", file_with_chunk(4, "")));
  mcap::MessageView m;
  EXPECT_THROW(r.next(m), std::runtime_error);
}

TEST(McapReader, Crc32MatchesTheCheckValue) {
  const std::string s = "123456789";
  EXPECT_EQ(mcap::crc32({reinterpret_cast<const uint8_t*>(s.data()), s.size()}), 0xCBF43926u);
  // Any length and split point gives the same as one pass (the 8-byte steps and the tail).
  std::vector<uint8_t> d(1000);
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = static_cast<uint8_t>(i * 13 + 5);
  uint32_t bytewise = 0xFFFFFFFFu;
  for (const uint8_t b : d) {
    bytewise ^= b;
    for (int k = 0; k < 8; ++k) bytewise = (bytewise >> 1) ^ (0xEDB88320u & (0u - (bytewise & 1u)));
  }
  bytewise ^= 0xFFFFFFFFu;
  EXPECT_EQ(mcap::crc32(d), bytewise);
  for (std::size_t cut : {1u, 7u, 8u, 9u, 500u, 999u})
    EXPECT_EQ(mcap::crc32(std::span(d).subspan(cut), mcap::crc32(std::span(d).first(cut))),
              bytewise);
}

// Chunks that overlap in time (messages written out of log-time order, as a wall clock stepped
// back would make them) come out in log-time order, file order among equal times.
TEST(McapReader, HandsOutLogTimeOrderAcrossOverlappingChunks) {
  const std::string path = tmp_path("reader-order.mcap");
  {
    wr::WriterOptions o;
    o.chunk_size = 200;
    wr::Writer w(path, o);
    const uint16_t ch = w.add_channel(0, "t", "cdr");
    // Three runs of times: 100..199, 50..149, 120..219 (step 1), each in several chunks.
    uint32_t seq = 0;
    for (uint64_t base : {100u, 50u, 120u})
      for (uint64_t t = base; t < base + 100; ++t) {
        ++seq;
        w.write_message(ch, seq, t, 0, std::vector<uint8_t>(8, static_cast<uint8_t>(seq)));
      }
  }
  mcap::Reader r(path);
  mcap::MessageView m;
  uint64_t last = 0, n = 0;
  uint32_t last_seq = 0;
  while (r.next(m)) {
    EXPECT_GE(m.log_time, last);
    if (m.log_time == last) {
      EXPECT_GT(m.sequence, last_seq) << "file order among equal times";
    }
    last = m.log_time;
    last_seq = m.sequence;
    ++n;
  }
  EXPECT_EQ(n, 300u);
  EXPECT_EQ(r.stats().out_of_order, 0u);
  // From time 140 on.
  r.seek(140);
  uint64_t from = 0;
  ASSERT_TRUE(r.next(m));
  EXPECT_EQ(m.log_time, 140u);
  ++from;
  while (r.next(m)) ++from;
  EXPECT_EQ(from, 300u - (140 - 100) - (140 - 50) - (140 - 120));
}

// A long file: the reader holds a chunk or two at a time, however many there are.
TEST(McapReader, MemoryDoesNotGrowWithTheFile) {
  const std::string path = tmp_path("reader-long.mcap");
  {
    wr::WriterOptions o;
    o.chunk_size = 64 << 10;
    wr::Writer w(path, o);
    const uint16_t ch = w.add_channel(0, "t", "cdr");
    std::vector<uint8_t> data(1000);
    for (uint32_t i = 0; i < 40'000; ++i) {
      data[0] = static_cast<uint8_t>(i);
      w.write_message(ch, i + 1, 1000 + i, 0, data);
    }
  }
  mcap::Reader r(path);
  EXPECT_GT(r.files().front().chunks, 500u);
  mcap::MessageView m;
  uint64_t n = 0;
  while (r.next(m)) ++n;
  EXPECT_EQ(n, 40'000u);
  EXPECT_LE(r.stats().peak_chunks, 2u);
  EXPECT_LE(r.stats().peak_buffered_bytes, 2u * ((64u << 10) + 2000u));
}

// The parts of a split recording: each a complete file; read as one session in any order; a
// part missing is a warning; files of two recordings, or a part twice, are errors.
TEST(McapReader, ReadsTheFilesOfASplitRecordingAsOneSession) {
  const std::string base = tmp_path("split.mcap");
  for (unsigned k = 0; k < 20; ++k) fs::remove(mcap::split_part_path(base, k));
  std::vector<std::string> parts;
  {
    wr::WriterOptions o;
    o.chunk_size = 256;
    o.split_bytes = 4096;
    o.compression = mcap::Compression::kZstd;
    wr::Writer w(base, o);
    const uint16_t s = w.add_schema("kudaku::SimStatus", "omgidl", std::vector<uint8_t>{'x'});
    const uint16_t ch = w.add_channel(s, "kudaku/SimStatus", "cdr");
    for (uint32_t i = 0; i < 2000; ++i)
      w.write_message(ch, i + 1, 1000 + i, 0, std::vector<uint8_t>(16, static_cast<uint8_t>(i * 7)));
    w.close();
    for (const auto& f : w.files()) parts.push_back(f.path);
  }
  ASSERT_GE(parts.size(), 3u);
  EXPECT_EQ(parts[0], mcap::split_part_path(base, 0));
  EXPECT_FALSE(fs::exists(base));
  for (const auto& p : parts) {
    mcap::Reader one(p);
    EXPECT_FALSE(one.truncated()) << p;
    EXPECT_EQ(one.channels().size(), 1u);
  }
  // The -o name, or the parts in any order.
  EXPECT_EQ(mcap::session_files(base), parts);
  std::vector<std::string> reversed(parts.rbegin(), parts.rend());
  mcap::Reader all(reversed);
  EXPECT_TRUE(all.warnings().empty());
  EXPECT_EQ(all.channels().size(), 1u);
  mcap::MessageView m;
  uint32_t expect = 1;
  while (all.next(m)) {
    ASSERT_EQ(m.sequence, expect) << "one session, in order";
    EXPECT_EQ(m.data[0], static_cast<uint8_t>((expect - 1) * 7));
    ++expect;
  }
  EXPECT_EQ(expect, 2001u);

  std::vector<std::string> without_first(parts.begin() + 1, parts.end());
  mcap::Reader gap(without_first);
  ASSERT_EQ(gap.warnings().size(), 1u);
  EXPECT_NE(gap.warnings()[0].find("part 0"), std::string::npos) << gap.warnings()[0];

  EXPECT_THROW(mcap::Reader(std::vector<std::string>{parts[0], parts[0]}), std::runtime_error);
  EXPECT_THROW(mcap::Reader(std::vector<std::string>{parts[0], write_sample("other.mcap")}),
               std::runtime_error);
}

}  // namespace
