#include "kudaku_client/output.hpp"

#include <spdlog/spdlog.h>

#include <cstdio>
#include <fstream>

namespace kudaku::client {

bool write_summary(const std::string& path, const std::string& text) {
  if (path == "-") {
    std::fputs(text.c_str(), stdout);
    std::fflush(stdout);
    return true;
  }
  std::ofstream f(path);
  f << text;
  f.close();
  if (!f) {
    spdlog::error("cannot write the JSON summary to '{}'", path);
    return false;
  }
  return true;
}

}  // namespace kudaku::client
