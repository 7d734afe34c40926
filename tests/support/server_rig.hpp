// A ServerLoop driven tick by tick in-process, and plain DDS clients beside it on participants of
// their own (written from idl/ alone, as any client on the domain would be): devices, a
// control client. For the safety tests (tests/safety) and anything else that needs the server's
// behaviour without a clock. Needs kudaku_server_loop and KUDAKU_SOURCE_DIR.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "app/control_plane.hpp"
#include "app/server_loop.hpp"
#include "dds/kudaku_dds.hpp"

namespace kudaku::test {

namespace kd = kudaku::dds;

inline std::string source_path(const std::string& rel) {
  return std::string(KUDAKU_SOURCE_DIR) + "/" + rel;
}

using Guid = std::array<std::uint8_t, 16>;
using Vec3d = std::array<double, 3>;
using Quat4d = std::array<double, 4>;
inline constexpr Quat4d kIdentity{1, 0, 0, 0};

inline double norm3(const double* v) { return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

inline Guid guid_of(dds_entity_t e) {
  dds_guid_t g{};
  EXPECT_EQ(dds_get_guid(e, &g), DDS_RETCODE_OK);
  Guid out{};
  std::copy(std::begin(g.v), std::end(g.v), out.begin());
  return out;
}

inline bool owned_by(const kudaku_ToolFeedback& fb, const Guid& g) {
  bool any = false;
  for (std::uint8_t b : fb.owner) any = any || b != 0;
  return any && std::equal(g.begin(), g.end(), std::begin(fb.owner));
}

/// A device: its own participant, a ToolCommand writer (the command preset: 20 ms deadline
/// offered) and a ToolFeedback reader (no requested deadline, see test_server_loop.cpp).
struct TestDevice {
  TestDevice(kd::Domain& domain, std::uint32_t tool)
      : participant(domain), cmd_topic(participant), fb_topic(participant), writer(cmd_topic),
        reader(fb_topic, kd::Qos(kd::preset_qos(kd::QosPreset::kFeedback)).deadline(DDS_INFINITY),
               16),
        tool_id(tool), guid(guid_of(writer.handle())) {}

  void send(const Vec3d& p, bool engaged = true, const Quat4d& q = kIdentity, std::uint64_t seq = 0) {
    kudaku_ToolCommand c{};
    c.tool_id = tool_id;
    c.seq = seq != 0 ? seq : ++next_seq;
    c.client_time_ns = static_cast<std::int64_t>(c.seq);
    for (int i = 0; i < 3; ++i) c.position[i] = p[static_cast<std::size_t>(i)];
    for (int i = 0; i < 4; ++i) c.orientation[i] = q[static_cast<std::size_t>(i)];
    c.engaged = engaged;
    ASSERT_EQ(writer.write(c), DDS_RETCODE_OK);
  }

  /// The newest feedback of the tool of tick `tick` (waits for the in-process delivery).
  kudaku_ToolFeedback feedback_of(std::uint64_t tick) {
    const dds_time_t deadline = dds_time() + DDS_SECS(10);
    for (;;) {
      if (reader.take_latest_per_key() > 0)
        for (const kudaku_ToolFeedback& f : reader.latest())
          if (f.tool_id == tool_id) last = f;
      if (last.tick == tick && received_any()) return last;
      if (dds_time() > deadline) {
        ADD_FAILURE() << "no feedback of tick " << tick << " for tool " << tool_id;
        return last;
      }
      reader.wait(DDS_MSECS(20));
    }
  }
  bool received_any() const { return last.server_time_ns != 0; }
  /// What the device renders: the force of feedback that names its writer, else zero.
  double rendered(const kudaku_ToolFeedback& fb) const { return owned_by(fb, guid) ? norm3(fb.force) : 0.0; }

  kd::Participant participant;
  kd::Topic<kudaku_ToolCommand> cmd_topic;
  kd::Topic<kudaku_ToolFeedback> fb_topic;
  kd::Writer<kudaku_ToolCommand> writer;
  kd::Reader<kudaku_ToolFeedback> reader;
  std::uint32_t tool_id;
  Guid guid;
  std::uint64_t next_seq = 0;
  kudaku_ToolFeedback last{};
};

/// A control client (its own participant), the request/reply pattern of docs/protocol.md.
struct TestOperator {
  explicit TestOperator(kd::Domain& domain, std::string id = "operator")
      : participant(domain), req_topic(participant), reply_topic(participant),
        requests(req_topic), replies(reply_topic, 64), client_id(std::move(id)) {}

  std::uint64_t send(kudaku_ControlCommand command, const std::string& argument = "",
                     const std::string& value = "", std::uint64_t request_id = 0) {
    kudaku_SimControlRequest r{};
    std::snprintf(r.client_id, sizeof r.client_id, "%s", client_id.c_str());
    r.request_id = request_id != 0 ? request_id : ++next_request_id;
    r.command = command;
    std::snprintf(r.argument, sizeof r.argument, "%s", argument.c_str());
    std::snprintf(r.value, sizeof r.value, "%s", value.c_str());
    EXPECT_EQ(requests.write(r), DDS_RETCODE_OK);
    return r.request_id;
  }
  /// A reply to `request_id` if it has arrived. Every reply is kept in `got`, in arrival order.
  bool reply_to(std::uint64_t request_id, kudaku_SimControlReply& out) {
    for (;;) {  // every sample, not the newest per client: replies share the client's instance
      kudaku_SimControlReply buf[16];
      void* ptrs[16];
      dds_sample_info_t infos[16];
      for (int i = 0; i < 16; ++i) ptrs[i] = &buf[i];
      const dds_return_t n = dds_take(replies.handle(), ptrs, infos, 16, 16);
      if (n <= 0) break;
      for (dds_return_t i = 0; i < n; ++i)
        if (infos[i].valid_data) got.push_back(buf[i]);
    }
    for (const kudaku_SimControlReply& r : got)
      if (client_id == r.client_id && r.request_id == request_id) {
        out = r;
        return true;
      }
    return false;
  }

  kd::Participant participant;
  kd::Topic<kudaku_SimControlRequest> req_topic;
  kd::Topic<kudaku_SimControlReply> reply_topic;
  kd::Writer<kudaku_SimControlRequest> requests;
  kd::Reader<kudaku_SimControlReply> replies;
  std::string client_id;
  std::uint64_t next_request_id = 0;
  std::vector<kudaku_SimControlReply> got;
};

/// The server: a ServerLoop on its own participant of a private loopback domain, its publisher
/// thread running (it resolves the owners' GUIDs for ToolFeedback.owner).
struct ServerRig {
  /// `scene_yaml`: a scene's text (written into a scenes directory of the rig's own), or empty
  /// for the default config's poke scene.
  explicit ServerRig(dds_domainid_t id, std::vector<std::string> sets = {},
                     const std::string& scene_yaml = "")
      : domain(id, kd::loopback_config()), participant(domain) {
    if (!scene_yaml.empty()) {
      dir = std::filesystem::temp_directory_path() /
            ("kudaku_rig_" + std::to_string(::getpid()) + "_" + std::to_string(id));
      std::filesystem::create_directories(dir);
      std::ofstream((dir / "scene.yaml").string()) << scene_yaml;
      sets.push_back("scene=" + (dir / "scene.yaml").string());
      sets.push_back("scenes.dir=" + dir.string());
    }
    cfg = config::load_server_config_file(source_path("config/server.yaml"), sets);
    profile = server::make_profile(cfg.device);
    loop = std::make_unique<server::ServerLoop>(
        cfg, profile, server::load_scene_for_device(cfg.scene, {}, profile), participant);
    loop->start_worker();
  }
  ~ServerRig() {
    loop->stop_worker();
    loop.reset();
    if (!dir.empty()) std::filesystem::remove_all(dir);
  }

  std::uint64_t tick() {
    loop->tick(0);
    EXPECT_TRUE(loop->flush_outputs());  // the output thread wrote its feedback and status
    return loop->world().state().tick;
  }
  /// One tick; the feedback `d` receives of it.
  kudaku_ToolFeedback tick(TestDevice& d) { return d.feedback_of(tick()); }

  /// Ticks (with the control plane between them) until `op` has the reply to `request_id`.
  kudaku_SimControlReply await(TestOperator& op, std::uint64_t request_id,
                               const std::function<void()>& each_tick = {}) {
    kudaku_SimControlReply r{};
    for (int k = 0; k < 20000; ++k) {
      loop->service_control();
      if (op.reply_to(request_id, r)) return r;
      if (each_tick) each_tick();
      tick();
    }
    ADD_FAILURE() << "no reply to request " << request_id;
    return r;
  }

  kd::Domain domain;
  kd::Participant participant;
  std::filesystem::path dir;
  config::ServerConfig cfg;
  haptics::DeviceProfile profile;
  std::unique_ptr<server::ServerLoop> loop;
};

}  // namespace kudaku::test
