// The DDS options every client shares (--domain, --dds-config) and the participant they open.
#pragma once

#include "dds/kudaku_dds.hpp"

#include <memory>
#include <optional>
#include <string>

namespace CLI {
class App;
}

namespace kudaku::client {

/// Largest domain id config/cyclonedds.xml has ports for (docs/protocol.md).
inline constexpr int kMaxDomainId = 231;

struct DdsOptions {
  int domain_id = 0;
  /// Empty: CYCLONEDDS_URI if set, else the built-in loopback configuration. Otherwise a file
  /// path, a file:// URI or inline XML ("<CycloneDDS>...").
  std::string config;
};

/// Adds --domain and --dds-config to `app`.
void add_dds_options(CLI::App& app, DdsOptions& options);

/// A participant joined as DdsOptions say, and the Domain that configures it when the
/// configuration is explicit. Members are destroyed participant first.
struct DdsSession {
  std::optional<dds::Domain> domain;
  std::optional<dds::Participant> participant;
  /// Where the configuration came from, for logs: "file:///.../cyclonedds.xml",
  /// "CYCLONEDDS_URI=...", "built-in loopback configuration".
  std::string config_source;

  DdsSession() = default;
  DdsSession(const DdsSession&) = delete;
  DdsSession& operator=(const DdsSession&) = delete;
  ~DdsSession() {
    participant.reset();
    domain.reset();
  }
};

/// The configuration string the options resolve to ("" = leave it to CYCLONEDDS_URI), and its
/// description. Throws std::runtime_error for a configuration file that does not exist.
std::pair<std::string, std::string> resolve_dds_config(const DdsOptions& options);

/// Opens the participant. Throws std::runtime_error (with the DDS error text) on failure.
std::unique_ptr<DdsSession> open_dds(const DdsOptions& options);

}  // namespace kudaku::client
