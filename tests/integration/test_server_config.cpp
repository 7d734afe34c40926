// server.yaml loading: defaults, overrides, precise errors (server/config/server_config.hpp).
#include <gtest/gtest.h>

#include "config/scene_loader.hpp"
#include "config/server_config.hpp"

namespace kudaku::config {
namespace {

std::string error_of(const std::string& yaml, const std::vector<std::string>& sets = {}) {
  try {
    load_server_config_string(yaml, "server.yaml", sets);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ServerConfig, ShippedFileLoadsWithItsDefaults) {
  const ServerConfig c = load_server_config_file(std::string(KUDAKU_SOURCE_DIR) + "/config/server.yaml");
  EXPECT_DOUBLE_EQ(c.period_s, 0.001);
  EXPECT_EQ(c.device.profile, "touch");
  EXPECT_DOUBLE_EQ(c.safety.watchdog_timeout_s, 0.010);
  EXPECT_NE(c.scene.find("config/scenes/poke.yaml"), std::string::npos) << c.scene;
  EXPECT_NE(c.dds.config_file.find("config/cyclonedds.xml"), std::string::npos);
}

TEST(ServerConfig, OverridesApply) {
  const ServerConfig c = load_server_config_string("period: 0.002\n", "s.yaml",
                                                   {"device.profile=falcon", "rt.priority=80"});
  EXPECT_DOUBLE_EQ(c.period_s, 0.002);
  EXPECT_EQ(c.device.profile, "falcon");
  EXPECT_EQ(c.rt.priority, 80);
}

TEST(ServerConfig, DeadlineQos) {
  const ServerConfig d = load_server_config_string("", "s.yaml");
  EXPECT_DOUBLE_EQ(d.dds.command_deadline_s, 0.020);
  EXPECT_DOUBLE_EQ(d.dds.feedback_deadline_s, 0.005);
  const ServerConfig c = load_server_config_string(
      "dds: {command_deadline: 0.05, feedback_deadline: 0.002}\n", "s.yaml");
  EXPECT_DOUBLE_EQ(c.dds.command_deadline_s, 0.05);
  EXPECT_DOUBLE_EQ(c.dds.feedback_deadline_s, 0.002);
  EXPECT_EQ(error_of("dds: {command_deadline: 0}\n"),
            "server.yaml:1:25: dds.command_deadline = 0: out of range, allowed [0.001, 10] s");
}

TEST(ServerConfig, ErrorsNameTheFileLineKeyValueAndRange) {
  EXPECT_EQ(error_of("period: 0.5\n"),
            "server.yaml:1:9: period = 0.5: out of range, allowed (0, 0.1] s");
  EXPECT_NE(error_of("device: {profile: phantom}\n").find("allowed values: touch, omni"),
            std::string::npos);
  EXPECT_NE(error_of("rt: {priorty: 5}\n").find("priorty"), std::string::npos);
  EXPECT_NE(error_of("", {"dds.domain=500"}).find("--set dds.domain"), std::string::npos);
  EXPECT_NE(error_of("safety: {workspace: {min: [0, 0, 0], max: [1, -1, 1]}}\n").find("axis y"),
            std::string::npos);
}

}  // namespace
}  // namespace kudaku::config
