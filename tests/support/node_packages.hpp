// Node.js tooling for the end-to-end tests: shell commands with their output, and pinned npm
// packages (Foxglove's and the MCAP project's own libraries: the readers, decoders and clients
// that are not kudaku's code) installed once into a prefix in the build tree. No skipping: a
// test that needs them fails when npm cannot install them.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace kudaku::test {

inline std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// Runs a shell command; returns its exit status (-1 if it did not exit) and appends its
/// output (stdout and stderr) to `out`.
inline int run_command(const std::string& cmd, std::string& out) {
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) return -1;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), p) != nullptr) out += buf.data();
  const int st = ::pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/// An npm package pinned to a version: {"@mcap/core", "2.2.2"}.
struct NodePackage {
  std::string name, version;
};

/// Installs `packages` into `prefix`/node_modules unless each is already there at its version.
/// Fails the calling test (ASSERT) when npm fails.
inline void ensure_node_packages(const std::string& npm, const std::string& prefix,
                                 const std::vector<NodePackage>& packages) {
  namespace fs = std::filesystem;
  auto installed = [&](const NodePackage& p) {
    const fs::path json = fs::path(prefix) / "node_modules" / p.name / "package.json";
    std::FILE* f = std::fopen(json.c_str(), "r");
    if (f == nullptr) return false;
    std::string text(4096, '\0');
    text.resize(std::fread(text.data(), 1, text.size(), f));
    std::fclose(f);
    return text.find("\"version\": \"" + p.version + "\"") != std::string::npos;
  };
  bool all = true;
  for (const auto& p : packages) all = all && installed(p);
  if (all) return;
  fs::create_directories(prefix);
  std::string specs;
  for (const auto& p : packages) specs += " " + shell_quote(p.name + "@" + p.version);
  std::string out;
  const int rc = run_command(
      npm + " install --prefix " + shell_quote(prefix) + " --no-audit --no-fund" + specs, out);
  ASSERT_EQ(rc, 0) << "npm install failed (is the npm registry reachable?):\n" << out;
  for (const auto& p : packages)
    ASSERT_TRUE(installed(p)) << p.name << "@" << p.version << ": " << out;
}

}  // namespace kudaku::test
