// Shared by tests/install: shell commands with their output, files, and waiting for a log line.
#pragma once

#include "support/test_files.hpp"

#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

namespace kudaku::test {

struct RunResult {
  int rc = -1;         ///< exit code (-1: did not exit normally)
  std::string output;  ///< stdout and stderr
};

/// Runs `command` with /bin/sh, stdout and stderr together.
inline RunResult run(const std::string& command) {
  RunResult r;
  std::FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int st = ::pclose(p);
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}


/// Single-quoted for /bin/sh.
inline std::string sh_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\'')
      q += "'\\''";
    else
      q += c;
  }
  return q + "'";
}

/// Waits up to `timeout_s` for `needle` in the file at `path`.
inline bool wait_for_text(const std::filesystem::path& path, const std::string& needle,
                          double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (slurp(path).find(needle) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

/// The number after `key` in `text` (e.g. "owned " in "owned 2890,"), or -1.
inline double number_after(const std::string& text, const std::string& key) {
  const auto pos = text.find(key);
  if (pos == std::string::npos) return -1;
  try {
    return std::stod(text.substr(pos + key.size()));
  } catch (...) {
    return -1;
  }
}

}  // namespace kudaku::test
