// The server for the DDS intake targets (fuzz_tool_command, fuzz_control_request): a ServerLoop
// on its own participant of a private loopback domain, built once per fuzzing process, with a
// writer of the fuzzed topic on the same participant whose samples reach the server's readers by
// local delivery, after Cyclone's deserialiser has checked the bytes (CdrInjector).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app/control_plane.hpp"
#include "app/scene_loading.hpp"
#include "app/server_loop.hpp"
#include "config/server_config.hpp"
#include "dds/kudaku_dds.hpp"
#include "fuzz_support.hpp"
#include "test_domains.hpp"

namespace kudaku::fuzz {

/// Loopback domain ids of tests/fuzz: 40 and 41, a range of their own
/// (tests/support/test_domains.hpp; docs/protocol.md, "Domain and configuration").
inline constexpr dds_domainid_t kToolCommandDomain = test::id(test::FuzzDomain::kToolCommand);
inline constexpr dds_domainid_t kControlRequestDomain = test::id(test::FuzzDomain::kControlRequest);

template <typename T>
struct ServerFuzzRig {
  ServerFuzzRig(dds_domainid_t id, const std::vector<std::string>& sets, const T& probe)
      : domain(id, dds::loopback_config()), participant(domain), topic(participant),
        writer(topic), probe_reader(dds_create_reader(participant.handle(), topic.handle(),
                                                       nullptr, nullptr)),
        cfg(config::load_server_config_file(std::string(KUDAKU_SOURCE_DIR) + "/config/server.yaml",
                                            sets)),
        profile(server::make_profile(cfg.device)),
        loop(std::make_unique<server::ServerLoop>(
            cfg, profile, server::load_scene_for_device(cfg.scene, {}, profile), participant)) {
    if (writer.write(probe) != DDS_RETCODE_OK) std::abort();
    injector.emplace(writer.handle(), probe_reader);
    dds_delete(probe_reader);  // the injected samples go to the server's readers only
  }

  dds::Domain domain;
  dds::Participant participant;
  dds::Topic<T> topic;
  dds::Writer<T> writer;
  dds_entity_t probe_reader;
  std::optional<CdrInjector> injector;
  config::ServerConfig cfg;
  haptics::DeviceProfile profile;
  std::unique_ptr<server::ServerLoop> loop;
};

/// The input cut into samples: each a little-endian uint16 length, then that many bytes.
inline std::vector<std::pair<const std::uint8_t*, std::size_t>> samples(const std::uint8_t* data,
                                                                       std::size_t size) {
  std::vector<std::pair<const std::uint8_t*, std::size_t>> out;
  std::size_t at = 0;
  while (at + 2 <= size) {
    const std::size_t n = static_cast<std::size_t>(data[at]) | (static_cast<std::size_t>(data[at + 1]) << 8);
    at += 2;
    const std::size_t take = n < size - at ? n : size - at;
    out.emplace_back(data + at, take);
    at += take;
  }
  return out;
}

}  // namespace kudaku::fuzz
