#include "common/install_dirs.hpp"

#include <cstdlib>
#include <system_error>
#include <vector>

// Compiled in by server/common/CMakeLists.txt (GNUInstallDirs' relative directories and the
// source tree's config/).
#ifndef KUDAKU_INSTALL_BINDIR
#error "KUDAKU_INSTALL_BINDIR must be defined"
#endif

namespace kudaku::common {

namespace fs = std::filesystem;

fs::path sysconf_dir_of(const fs::path& prefix) {
  const fs::path p = prefix.lexically_normal();
  if (p == "/usr" || p == "/usr/") return "/etc";
  auto it = p.begin();
  if (it != p.end() && *it == "/" && ++it != p.end() && *it == "opt" && ++it != p.end())
    return fs::path("/etc/opt") / fs::relative(p, "/opt");
  return p / "etc";
}

std::optional<InstallDirs> install_dirs_of(const fs::path& executable) {
  const fs::path bindir = fs::path(KUDAKU_INSTALL_BINDIR).lexically_normal();
  fs::path dir = executable.parent_path();
  // <prefix>/<bindir>: strip bindir's components from the end, checking each.
  std::vector<fs::path> parts(bindir.begin(), bindir.end());
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
    if (*it == "." || it->empty()) continue;
    if (dir.filename() != *it) return std::nullopt;
    dir = dir.parent_path();
  }
  InstallDirs d;
  d.prefix = dir;
  d.data = dir / KUDAKU_INSTALL_DATADIR / "kudaku";
  std::error_code ec;
  if (!fs::is_directory(d.data, ec)) return std::nullopt;
  d.sysconf = sysconf_dir_of(dir) / "kudaku";
  return d;
}

std::optional<InstallDirs> installed_dirs() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return std::nullopt;
  return install_dirs_of(exe);
}

std::string default_server_config(const char* env_config, const fs::path& executable) {
  if (env_config != nullptr && *env_config != '\0') return env_config;
  if (const auto d = install_dirs_of(executable)) return (d->sysconf / "server.yaml").string();
  return (fs::path(KUDAKU_SOURCE_CONFIG_DIR) / "server.yaml").string();
}

std::string default_server_config() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return default_server_config(std::getenv("KUDAKU_CONFIG"), ec ? fs::path() : exe);
}

}  // namespace kudaku::common
