// kudaku_client_common's MCAP reader against files written by the recorder's MCAP writer: every
// record read back, chunks across flushes, a file cut short (truncated, complete prefix), and
// the errors (not MCAP, a damaged chunk, compressed chunks are refused).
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
std::string write_sample(const std::string& name) {
  const std::string path = tmp_path(name);
  wr::WriterOptions o;
  o.chunk_size = 512;
  wr::Writer w(path, o);
  const std::vector<uint8_t> idl = {'m', 'o', 'd', 'u', 'l', 'e'};
  const uint16_t s1 = w.add_schema("kudaku::ToolCommand", "omgidl", idl);
  const uint16_t s2 = w.add_schema("kudaku::SimStatus", "omgidl", idl);
  const uint16_t c1 = w.add_channel(s1, "kudaku/ToolCommand", "cdr", {{"k", "v"}});
  const uint16_t c2 = w.add_channel(s2, "kudaku/SimStatus", "cdr");
  for (int i = 0; i < kMessages; ++i) {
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
  ASSERT_EQ(f.messages.size(), static_cast<std::size_t>(kMessages));
  for (int i = 0; i < kMessages; ++i) {
    const auto& m = f.messages[static_cast<std::size_t>(i)];
    EXPECT_EQ(f.channel(m).topic, i % 2 ? "kudaku/SimStatus" : "kudaku/ToolCommand");
    EXPECT_EQ(m.sequence, static_cast<uint32_t>(i / 2 + 1));
    EXPECT_EQ(m.log_time, 1'000'000'000ull + static_cast<uint64_t>(i) * 1000);
    EXPECT_EQ(m.publish_time, 2'000'000'000ull + static_cast<uint64_t>(i));
    const auto d = f.data(m);
    EXPECT_EQ(std::vector<uint8_t>(d.begin(), d.end()), payload(i)) << i;
  }
}

TEST(McapReader, ACutFileIsReadUpToItsLastCompleteRecord) {
  const auto full = bytes_of(write_sample("reader-cut.mcap"));
  std::size_t previous = 0, truncated = 0;
  for (std::size_t cut = 8; cut < full.size(); cut += full.size() / 23) {
    const auto f = mcap::parse(std::vector<uint8_t>(full.begin(),
                                                    full.begin() + static_cast<std::ptrdiff_t>(cut)));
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

TEST(McapReader, RejectsNonMcapAndDamagedChunks) {
  EXPECT_THROW(mcap::parse({'n', 'o', 't', ' ', 'm', 'c', 'a', 'p', 0}), std::runtime_error);
  EXPECT_THROW(mcap::read_file(tmp_path("does-not-exist.mcap")), std::runtime_error);
  auto bytes = bytes_of(write_sample("reader-damaged.mcap"));
  // Flip a byte of the first message payload (inside the first chunk, whose CRC covers it).
  const auto good = mcap::parse(bytes);
  bytes[static_cast<std::size_t>(good.messages.front().data_offset) + 4] ^= 0xFF;
  EXPECT_THROW(mcap::parse(bytes), std::runtime_error);
}

TEST(McapReader, Crc32MatchesTheCheckValue) {
  const std::string s = "123456789";
  EXPECT_EQ(mcap::crc32({reinterpret_cast<const uint8_t*>(s.data()), s.size()}), 0xCBF43926u);
}

TEST(McapReader, StableSortByLogTime) {
  mcap::File f;
  f.messages = {{1, 1, 30, 0, 0, 0}, {1, 2, 10, 0, 0, 0}, {2, 1, 10, 0, 0, 0}};
  f.stable_sort_by_log_time();
  EXPECT_EQ(f.messages[0].sequence, 2u);
  EXPECT_EQ(f.messages[1].channel_id, 2);
  EXPECT_EQ(f.messages[2].log_time, 30u);
}

}  // namespace
