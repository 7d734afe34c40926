#include "kudaku_client/dds_options.hpp"

#include <CLI/CLI.hpp>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

namespace kudaku::client {

void add_dds_options(CLI::App& app, DdsOptions& options) {
  app.add_option("--domain", options.domain_id,
                 "DDS domain id: the same for the server and all its clients (0.." +
                     std::to_string(kMaxDomainId) + ")")
      ->check(CLI::Range(0, kMaxDomainId))
      ->capture_default_str();
  app.add_option("--dds-config", options.config,
                 "Cyclone DDS configuration: a file (e.g. config/cyclonedds.xml), a file:// URI or "
                 "inline XML. Default: $CYCLONEDDS_URI, or when that is unset the built-in "
                 "loopback configuration (same as config/cyclonedds.xml)");
}

std::pair<std::string, std::string> resolve_dds_config(const DdsOptions& options) {
  const std::string& c = options.config;
  if (!c.empty()) {
    if (c.front() == '<') return {c, "inline XML configuration"};
    if (c.rfind("file://", 0) == 0) return {c, c};
    std::error_code ec;
    if (!std::filesystem::is_regular_file(c, ec))
      throw std::runtime_error("DDS configuration file '" + c +
                               "' not found (give a path like config/cyclonedds.xml)");
    const std::string uri = dds::config_file_uri(std::filesystem::absolute(c).string());
    return {uri, uri};
  }
  const char* env = std::getenv("CYCLONEDDS_URI");
  if (env != nullptr && *env != '\0') return {"", std::string("CYCLONEDDS_URI=") + env};
  return {dds::loopback_config(), "built-in loopback configuration (CYCLONEDDS_URI is unset)"};
}

std::unique_ptr<DdsSession> open_dds(const DdsOptions& options) {
  if (options.domain_id < 0 || options.domain_id > kMaxDomainId)
    throw std::runtime_error("domain id " + std::to_string(options.domain_id) +
                             " is outside 0.." + std::to_string(kMaxDomainId));
  auto [config, source] = resolve_dds_config(options);
  auto session = std::make_unique<DdsSession>();
  session->config_source = source;
  const auto id = static_cast<dds_domainid_t>(options.domain_id);
  try {
    if (!config.empty()) session->domain.emplace(id, config);
    session->participant.emplace(id);
  } catch (const dds::DdsError& e) {
    throw std::runtime_error(std::string("cannot join DDS domain ") +
                             std::to_string(options.domain_id) + " with " + source + ": " +
                             e.what());
  }
  return session;
}

}  // namespace kudaku::client
