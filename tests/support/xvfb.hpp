// An Xvfb for the tests that look at what kudaku-view draws (tests/viewer): software OpenGL
// (Mesa llvmpipe), no TCP, on the first free display number from `first` (a display is taken
// when its lock file or socket exists), at most 40 numbers on. `display` is empty when none
// started (its log is DIR/xvfb.log); the server is stopped with the object.
#pragma once

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"

namespace kudaku::test {

struct Xvfb {
  std::unique_ptr<Child> child;
  std::string display;
  Xvfb(const std::string& program, int first, const std::string& dir) {
    namespace fs = std::filesystem;
    for (int n = first; n < first + 40 && display.empty(); ++n) {
      const std::string lock = "/tmp/.X" + std::to_string(n) + "-lock";
      const std::string sock = "/tmp/.X11-unix/X" + std::to_string(n);
      if (fs::exists(lock) || fs::exists(sock)) continue;
      child = std::make_unique<Child>(
          std::vector<std::string>{program, ":" + std::to_string(n), "-screen", "0", "1280x1024x24",
                                   "-nolisten", "tcp", "-noreset"},
          dir + "/xvfb.log");
      for (int i = 0; i < 500 && child->running(); ++i) {
        if (fs::exists(sock)) {
          display = ":" + std::to_string(n);
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      if (display.empty()) child.reset();
    }
  }
};

}  // namespace kudaku::test
