// kudaku-trace (tools/kudaku_trace.cpp) as a user runs it: --tool-move presses a scene's tool into
// its body and reports the tool's surface contact; bad values are refused by name.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

const std::string kScenes = std::string(KUDAKU_SOURCE_DIR) + "/config/scenes/";

struct TraceRun {
  int rc = -1;
  std::string out;  // stdout and stderr
};

TraceRun trace(const std::string& args) {
  TraceRun r;
  const std::string cmd = std::string(KUDAKU_TRACE_BIN) + " " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), p) != nullptr) r.out += buf.data();
  const int st = ::pclose(p);
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

TEST(KudakuTrace, AToolMovedIntoTheDemoBlockReportsItsSurfaceContact) {
  const std::string csv = (std::filesystem::temp_directory_path() / "kudaku_trace_tool.csv").string();
  const TraceRun r = trace(kScenes + "demo.yaml --duration 0.8 --tool-move 0 0 -0.012 --tool-speed 0.02 --runs 1 --csv " + csv);
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("| steps with the tool pressing |"), std::string::npos) << r.out;
  std::ifstream f(csv);
  std::string header;
  std::getline(f, header);
  // The tool's columns: its time a step, and the triangles pressed and looked at.
  std::stringstream hs(header);
  std::string col;
  int i = 0, us = -1, pressed = -1, looked = -1;
  while (std::getline(hs, col, ',')) {
    if (col == "tool_contact_us") us = i;
    if (col == "tool_surface_contacts") pressed = i;
    if (col == "tool_contact_candidates") looked = i;
    ++i;
  }
  ASSERT_GE(us, 0) << header;
  ASSERT_GE(pressed, 0) << header;
  ASSERT_GE(looked, 0) << header;
  int rows = 0, pressing = 0;
  std::string line;
  while (std::getline(f, line)) {
    std::stringstream ls(line);
    int c = 0;
    long p = 0, l = 0;
    while (std::getline(ls, col, ',')) {
      if (c == pressed) p = std::stol(col);
      if (c == looked) l = std::stol(col);
      ++c;
    }
    ++rows;
    if (p > 0) {
      ++pressing;
      EXPECT_GE(l, p);  // every pressed triangle was looked at
    }
  }
  EXPECT_EQ(rows, 800);
  // 2 mm above the face at 2 cm/s: in contact from about 0.1 s on.
  EXPECT_GT(pressing, 500);
  std::filesystem::remove(csv);
}

TEST(KudakuTrace, ABadToolMoveIsRefusedByName) {
  struct Case {
    std::string args;
    int rc;  // CLI11's own checks exit with its code, kudaku-trace's with 2
    const char* message;
  };
  for (const Case& c : {Case{"demo.yaml --tool-move nan 0 0", 2, "--tool-move: nan is not a distance"},
                        Case{"demo.yaml --tool-move 0 0 -20", 2, "--tool-move: -20 is not a distance in [-10, 10] m"},
                        Case{"pattern_a.yaml --tool-move 0 0 -0.01", 2, "has no tool"},
                        Case{"demo.yaml --tool-move 0 0 -0.01 --tool-speed 0", -1, "--tool-speed"}}) {
    const TraceRun r = trace(kScenes + c.args + " --duration 0.01");
    if (c.rc >= 0) {
      EXPECT_EQ(r.rc, c.rc) << c.args;
    } else {
      EXPECT_NE(r.rc, 0) << c.args;
    }
    EXPECT_NE(r.out.find(c.message), std::string::npos) << c.args << ": " << r.out;
  }
}

}  // namespace
