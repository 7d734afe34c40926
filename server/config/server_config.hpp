// config/server.yaml -> ServerConfig: what kudaku-server runs (docs/server.md, "Configuration").
//
// Same contract as the scene loader: a complete, valid ServerConfig or a ConfigError whose
// message names file:line:col (or the --set override), the key path, the value and what is
// allowed. Defaults live in the struct initialisers below and nowhere else.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace kudaku::config {

struct DeviceConfig {
  std::string profile = "touch";      ///< haptics::builtin_profile name
  // Overrides of the profile's values; negative: keep the profile's.
  double max_force_n = -1;
  double max_torque_nm = -1;
  double coupling_stiffness_n_per_m = -1;
  double coupling_damping_ns_per_m = -1;
  double max_force_rate_n_per_s = -1;
  double max_tool_speed_m_per_s = -1;
  double max_tool_angular_speed_rad_per_s = -1;
};

/// docs/safety.md: ownership, transitions, the engage ramp.
struct SafetyConfig {
  double watchdog_timeout_s = 0.010;
  double watchdog_ramp_s = 0.010;       ///< also the ramp to zero of a pause or a scene swap
  double quaternion_tolerance = 1e-3;
  std::string speed_policy = "reanchor";  ///< a jump: "reanchor" or "reject"
  std::array<double, 3> workspace_min_m{-0.5, -0.5, -0.1};
  std::array<double, 3> workspace_max_m{0.5, 0.5, 0.8};
  /// After a transition (new owner, jump, switch pressed again, resume, new scene): the force
  /// ramps from 0 to full over this, once the tool has reached the device's pose [s].
  double engage_ramp_s = 0.25;
  double anchor_speed_m_per_s = 0.1;           ///< the re-anchored tool approaches the device
  double anchor_angular_speed_rad_per_s = 1.0;  ///< ... and turns toward it at most this fast
  double anchor_settle_s = 0.05;  ///< time constant of the approach's last part [s]
};

/// What LOAD_SCENE may load (docs/safety.md, "The control plane").
struct ScenesConfig {
  std::string dir = "scenes";                ///< relative paths: to the server.yaml's directory
  std::uint64_t max_file_bytes = 1 << 20;
  std::uint64_t max_masses = 200000;
  double step_budget = 0.8;                  ///< of the period, for the estimated step time
  double step_cost_per_mass_us = 0;          ///< [us]; 0: measured at start
};

/// The control plane's bounds.
struct ControlConfig {
  int max_clients = 64;            ///< client records kept for duplicate detection (LRU)
  int max_requests_per_tick = 4;   ///< requests handled per period; the rest wait
};

struct DdsConfig {
  int domain_id = 0;
  /// Cyclone configuration file; empty: CYCLONEDDS_URI (or Cyclone's defaults).
  std::string config_file;
  int max_tools = 8;  ///< ToolCommand reader capacity (instances per take)
  /// Deadline QoS (docs/protocol.md, "QoS"): requested on ToolCommand, offered on ToolFeedback.
  /// Deadlines match when offered <= requested: a client writer offering 20 ms does not match a
  /// shorter command deadline, and a client reader requesting 5 ms does not match a longer
  /// feedback deadline.
  double command_deadline_s = 0.020;
  double feedback_deadline_s = 0.005;
};

struct RtConfig {
  int priority = 0;    ///< SCHED_FIFO 1..99; 0: SCHED_OTHER
  int cpu = -1;        ///< pin the tick thread; -1: no affinity
  bool mlock = false;  ///< mlockall in the init phase
  /// Threads that step the world, the tick thread included (core::WorldOptions::threads): the
  /// extra ones run at the tick's SCHED_FIFO priority; scenes below core's size threshold step
  /// on the tick thread alone. The result is bit-identical for any value.
  int step_threads = 1;
};

struct ServerConfig {
  std::string scene = "scenes/poke.yaml";  ///< relative paths: to the server.yaml's directory
  double period_s = 0.001;                 ///< tick period [s]
  int state_every_ticks = 10;              ///< BodyState every N ticks (N = 1: every tick)
  /// WorldSnapshot every this many seconds of simulated time (at ticks that are multiples of
  /// it), besides the requested ones; 0: only on request.
  double snapshot_every_s = 10.0;
  int profile_every_ticks = 100;           ///< SimProfile window [ticks]
  std::string log_level = "info";          ///< trace, debug, info, warn, error
  DeviceConfig device;
  SafetyConfig safety;
  DdsConfig dds;
  RtConfig rt;
  ScenesConfig scenes;
  ControlConfig control;
};

/// Loads a server.yaml. `overrides` are "PATH=VALUE" (the server's --set), applied before
/// validation. A relative `scene` is resolved against the file's directory (a scene given by an
/// override stays relative to the working directory).
ServerConfig load_server_config_file(const std::string& path,
                                     const std::vector<std::string>& overrides = {});
/// Same from text; relative scene paths are left as they are.
ServerConfig load_server_config_string(const std::string& yaml_text,
                                       const std::string& source_name,
                                       const std::vector<std::string>& overrides = {});

}  // namespace kudaku::config
