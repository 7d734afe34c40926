// Files for the end-to-end tests: the whole text of one (a child's output, a summary, a CSV).
#pragma once

#include <fstream>
#include <sstream>
#include <string>

namespace kudaku::test {

/// The file's whole content ("" when it cannot be read).
inline std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

}  // namespace kudaku::test
