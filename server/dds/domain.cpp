#include "dds/domain.hpp"

#include "dds/error.hpp"

#include <filesystem>

namespace kudaku::dds {

Domain::Domain(dds_domainid_t id, const std::string& config)
    : id_(id),
      domain_(check_entity(dds_create_domain(id, config.c_str()), "dds_create_domain",
                           "domain " + std::to_string(id))) {}

Participant::Participant(dds_domainid_t id)
    : domain_id_(id),
      participant_(check_entity(dds_create_participant(id, nullptr, nullptr),
                                "dds_create_participant", "domain " + std::to_string(id))) {}

std::string loopback_config(uint32_t max_auto_participant_index) {
  // Keep in step with config/cyclonedds.xml (tests/dds checks both work); see the comments there.
  return "<CycloneDDS><Domain id=\"any\">"
         "<General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
         "<AllowMulticast>false</AllowMulticast><MaxMessageSize>65500B</MaxMessageSize></General>"
         "<Discovery><Peers><Peer address=\"127.0.0.1\"/></Peers>"
         "<ParticipantIndex>auto</ParticipantIndex>"
         "<MaxAutoParticipantIndex>" +
         std::to_string(max_auto_participant_index) +
         "</MaxAutoParticipantIndex></Discovery>"
         "<Tracing><Verbosity>warning</Verbosity><OutputFile>stderr</OutputFile></Tracing>"
         "</Domain></CycloneDDS>";
}

std::string config_file_uri(const std::string& path) {
  return "file://" + std::filesystem::absolute(path).string();
}

}  // namespace kudaku::dds
