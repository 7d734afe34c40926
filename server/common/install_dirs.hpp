// Where a kudaku program finds its files: installed (cmake --install, the .deb) or in the build
// tree it was built in (docs/deploy.md, "Installed layout").
//
// An installed program lives in <prefix>/bin next to <prefix>/share/kudaku (scenes, IDL) and
// reads <sysconfdir>/kudaku (server.yaml, the Cyclone configurations); the prefix is found from
// the program's own path at run time, so an installed tree can be moved or installed into any
// prefix (cmake --install build --prefix DIR). A program run from the build tree uses the source
// tree's config/ instead (its path compiled in). $KUDAKU_CONFIG overrides both.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

namespace kudaku::common {

struct InstallDirs {
  std::filesystem::path prefix;   ///< e.g. /usr
  std::filesystem::path sysconf;  ///< <sysconfdir>/kudaku, e.g. /etc/kudaku
  std::filesystem::path data;     ///< <datadir>/kudaku, e.g. /usr/share/kudaku
};

/// sysconfdir of an install prefix, as GNUInstallDirs places it and the install rules write it:
/// /etc for /usr, /etc/opt/NAME for /opt/NAME, else <prefix>/etc.
std::filesystem::path sysconf_dir_of(const std::filesystem::path& prefix);

/// The directories of an installed program at `executable` (a path): when it lies in
/// <prefix>/<bindir> and <prefix>/<datadir>/kudaku is a directory. Otherwise (a build tree, a
/// copied binary) nullopt.
std::optional<InstallDirs> install_dirs_of(const std::filesystem::path& executable);

/// install_dirs_of the running program (/proc/self/exe).
std::optional<InstallDirs> installed_dirs();

/// The server configuration kudaku-server reads when no --config is given: $KUDAKU_CONFIG when
/// set and not empty; else, installed, <sysconfdir>/kudaku/server.yaml; else the source tree's
/// config/server.yaml.
std::string default_server_config();

/// The same for a given environment value and executable path (for tests).
std::string default_server_config(const char* env_config,
                                  const std::filesystem::path& executable);

}  // namespace kudaku::common
