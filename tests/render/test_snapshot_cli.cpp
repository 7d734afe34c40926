// kudaku-sim --snapshot: the files it lists in its JSON summary exist, are PNGs of the asked size,
// are the same bytes on a second run, and bad options are refused.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
const std::string kScenes = std::string(KUDAKU_SOURCE_DIR) + "/config/scenes/";

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("kudaku_snapshot_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

int run(const std::string& args) {
  const std::string cmd = std::string(KUDAKU_SIM_BIN) + " " + args + " > /dev/null 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

nlohmann::json run_json(const std::string& args, const fs::path& dir) {
  const fs::path json = dir.string() + ".json";
  EXPECT_EQ(run(args + " --quiet --json " + json.string()), 0) << args;
  std::ifstream f(json);
  nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
  fs::remove(json);
  return j;
}

std::vector<std::uint8_t> read_bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// Width and height from the PNG's IHDR chunk.
std::pair<std::uint32_t, std::uint32_t> png_size(const std::vector<std::uint8_t>& b) {
  if (b.size() < 24 || b[0] != 0x89 || b[1] != 'P' || b[12] != 'I' || b[13] != 'H') return {0, 0};
  auto be32 = [&](std::size_t o) {
    return (std::uint32_t{b[o]} << 24) | (std::uint32_t{b[o + 1]} << 16) |
           (std::uint32_t{b[o + 2]} << 8) | std::uint32_t{b[o + 3]};
  };
  return {be32(16), be32(20)};
}

std::vector<std::string> listed(const nlohmann::json& j) {
  std::vector<std::string> out;
  if (j.contains("snapshots")) {
    for (const auto& s : j["snapshots"]) out.push_back(s.get<std::string>());
  }
  return out;
}

TEST(SnapshotCli, AtTimesWritesTheListedFiles) {
  const fs::path dir = fresh_dir("at");
  const nlohmann::json j =
      run_json(kScenes + "drop.yaml --duration 0.1 --snapshot " + dir.string() +
                   " --snapshot-at 0,0.05,0.1 --snapshot-size 320x240 --snapshot-view 60,10",
               dir);
  const std::vector<std::string> files = listed(j);
  ASSERT_EQ(files.size(), 3u);
  EXPECT_EQ(files[0], (dir / "drop_t0.000.png").string());
  EXPECT_EQ(files[1], (dir / "drop_t0.050.png").string());
  EXPECT_EQ(files[2], (dir / "drop_t0.100.png").string());
  for (const std::string& f : files) {
    ASSERT_TRUE(fs::exists(f)) << f;
    EXPECT_EQ(png_size(read_bytes(f)), std::make_pair(320u, 240u)) << f;
  }
  // Nothing else in the directory.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator{}), 3);
  fs::remove_all(dir);
}

TEST(SnapshotCli, EveryIntervalAndTheLastStep) {
  const fs::path dir = fresh_dir("every");
  const nlohmann::json j = run_json(kScenes + "classes/crack.yaml --duration 0.25 --snapshot " +
                                        dir.string() + " --snapshot-every 0.1",
                                    dir);
  const std::vector<std::string> files = listed(j);
  ASSERT_EQ(files.size(), 4u);  // 0, 0.1, 0.2 and the end, 0.25
  EXPECT_EQ(files.back(), (dir / "crack_t0.250.png").string());
  for (const std::string& f : files) {
    EXPECT_EQ(png_size(read_bytes(f)), std::make_pair(800u, 600u)) << f;
  }
  fs::remove_all(dir);
}

TEST(SnapshotCli, DefaultIsStartAndEndAndRunsAreByteIdentical) {
  const fs::path a = fresh_dir("det_a"), b = fresh_dir("det_b");
  const std::string args = kScenes + "classes/smash.yaml --duration 0.15 --snapshot-size 200x150 ";
  const std::vector<std::string> fa = listed(run_json(args + "--snapshot " + a.string(), a));
  const std::vector<std::string> fb = listed(run_json(args + "--snapshot " + b.string(), b));
  ASSERT_EQ(fa.size(), 2u);
  ASSERT_EQ(fb.size(), 2u);
  for (std::size_t i = 0; i < fa.size(); ++i) {
    EXPECT_EQ(fs::path(fa[i]).filename(), fs::path(fb[i]).filename());
    EXPECT_EQ(read_bytes(fa[i]), read_bytes(fb[i])) << fa[i];
  }
  EXPECT_NE(read_bytes(fa[0]), read_bytes(fa[1])) << "the start and the end differ";
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(SnapshotCli, NoSnapshotsKeyWithoutTheOption) {
  const fs::path dir = fresh_dir("none");
  const nlohmann::json j = run_json(kScenes + "drop.yaml --duration 0.01", dir);
  EXPECT_FALSE(j.contains("snapshots"));
  EXPECT_FALSE(fs::exists(dir));
}

TEST(SnapshotCli, BadOptionsAreUsageErrors) {
  const fs::path dir = fresh_dir("bad");
  const std::string base = kScenes + "drop.yaml --duration 0.01 --quiet ";
  EXPECT_EQ(run(base + "--snapshot " + dir.string() + " --snapshot-size 800"), 1);
  EXPECT_EQ(run(base + "--snapshot " + dir.string() + " --snapshot-size 0x10"), 1);
  EXPECT_EQ(run(base + "--snapshot " + dir.string() + " --snapshot-view 10"), 1);
  EXPECT_EQ(run(base + "--snapshot " + dir.string() + " --snapshot-view 10,95"), 1);
  EXPECT_NE(run(base + "--snapshot-every 0.1"), 0) << "needs --snapshot";
  EXPECT_NE(run(base + "--snapshot " + dir.string() + " --snapshot-every 0.1 --snapshot-at 0"), 0);
  EXPECT_NE(run(base + "--snapshot /proc/kudaku_cannot_create"), 0);
  fs::remove_all(dir);
}

}  // namespace
