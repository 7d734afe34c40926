// Domains and participants.
//
// Which configuration a process runs with (docs/protocol.md, "Domain and configuration"):
// - Domain(id, config) creates domain `id` from an explicit configuration (XML text or
//   "file://" URIs); Participants of that id created while it lives use it. Tests do this so
//   they are hermetic whatever CYCLONEDDS_URI says.
// - Without a Domain object, the first Participant of an id makes Cyclone create the domain from
//   the CYCLONEDDS_URI environment variable (or its built-in defaults if that is unset).
#pragma once

#include "dds/entity.hpp"

#include <dds/dds.h>

#include <cstdint>
#include <string>

namespace kudaku::dds {

/// An explicitly configured domain. Deleting it deletes every participant in it.
class Domain {
 public:
  /// `config` is what CYCLONEDDS_URI may hold: XML ("<CycloneDDS>...</CycloneDDS>") and/or
  /// comma-separated "file://" URIs. Its Domain element should say id="any" (as
  /// config/cyclonedds.xml does): Cyclone ignores a configuration whose id differs from `id`.
  /// Throws DdsError: invalid configuration (DDS_RETCODE_ERROR), or a domain `id` that already
  /// exists in this process (DDS_RETCODE_PRECONDITION_NOT_MET).
  Domain(dds_domainid_t id, const std::string& config);

  dds_domainid_t id() const noexcept { return id_; }
  dds_entity_t handle() const noexcept { return domain_.get(); }

 private:
  dds_domainid_t id_;
  Entity domain_;
};

/// A domain participant. Owns every topic, reader, writer and waitset created through it.
class Participant {
 public:
  /// Joins domain `id`, configured by a live Domain of that id or else by CYCLONEDDS_URI.
  explicit Participant(dds_domainid_t id);
  explicit Participant(const Domain& domain) : Participant(domain.id()) {}

  dds_domainid_t domain_id() const noexcept { return domain_id_; }
  dds_entity_t handle() const noexcept { return participant_.get(); }

 private:
  dds_domainid_t domain_id_;
  Entity participant_;
};

/// The loopback configuration of config/cyclonedds.xml as an XML string (Domain id="any"): only
/// interface lo, no multicast, unicast discovery of peer 127.0.0.1, participant index auto up to
/// `max_auto_participant_index`. For tests and tools that must not depend on a file.
std::string loopback_config(uint32_t max_auto_participant_index = 100);

/// "file://<absolute path>", the form Cyclone takes for a configuration file.
std::string config_file_uri(const std::string& path);

}  // namespace kudaku::dds
