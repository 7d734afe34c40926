// kudaku-server: the live, real-time server (docs/server.md).
//
// Init phase: configuration (config/server.yaml + command line), the scene, the World, every DDS
// entity, topology, memory locking and scheduling. Run phase: ServerLoop::run ticks at
// t0 + k * period until SIGINT/SIGTERM, then a zero-force ToolFeedback for every tool, a
// STOPPING status and the loop's statistics (docs/server.md, "Stopping"; docs/safety.md).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <atomic>
#include <csignal>
#include <cstring>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>
#include <chrono>
#include <exception>
#include <thread>

#include "app/control_plane.hpp"
#include "app/server_loop.hpp"
#include "config/scene_loader.hpp"
#include "config/server_config.hpp"
#include "rt/sched.hpp"

namespace {

std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free);  // safe to set from a signal handler

extern "C" void on_signal(int) { g_stop.store(true); }

void install_stop_handlers() {
  struct sigaction sa {};
  sigemptyset(&sa.sa_mask);
  sa.sa_handler = on_signal;
  sa.sa_flags = 0;  // no SA_RESTART: a blocking call returns early
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
}

// Exit codes (also in --help and docs/server.md).
constexpr int kExitOk = 0, kExitConfig = 2, kExitDds = 3, kExitCommandLog = 4, kExitInternal = 5;

}  // namespace

namespace {

int run_server(int argc, char** argv);

}  // namespace

int main(int argc, char** argv) {
  // Stop requests count from the very start (a signal during the init phase ends it cleanly).
  install_stop_handlers();
  try {
    return run_server(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "kudaku-server: internal error: " << e.what() << '\n';
  } catch (...) {
    std::cerr << "kudaku-server: internal error (unknown exception)\n";
  }
  return kExitInternal;
}

namespace {

int run_server(int argc, char** argv) {
  using namespace kudaku;
  std::string config_path = "config/server.yaml";
  std::vector<std::string> sets, scene_sets;
  std::optional<std::string> scene, dds_config, device, log_level, log_commands;
  std::optional<double> period;
  std::optional<int> domain, priority, cpu, state_every;
  bool mlock = false;
  std::uint64_t max_ticks = 0;

  CLI::App app{
      "kudaku-server: the real-time server. Steps the scene at 1 kHz with the poses of the haptic\n"
      "tools (kudaku/ToolCommand) and publishes their reaction forces (kudaku/ToolFeedback), the\n"
      "bodies and the loop's status over DDS. Ctrl-C (or SIGTERM) stops it: zero force to every\n"
      "tool, then the loop statistics.\n"
      "Exit codes: 0 done, 1 usage, 2 configuration error, 3 DDS error, 4 the command log could\n"
      "not be written completely, 5 internal error."};
  app.add_option("--config,-c", config_path, "server configuration (YAML)")
      ->capture_default_str();
  app.add_option("--set", sets,
                 "override a server.yaml value, e.g. --set safety.watchdog_timeout=0.02 "
                 "(repeatable)");
  app.add_option("--scene", scene, "scene file (overrides server.yaml's scene)");
  app.add_option("--scene-set", scene_sets,
                 "override a scene value, as kudaku-sim --set (repeatable)");
  app.add_option("--period", period, "tick period [s] (default 0.001)");
  app.add_option("--state-every", state_every, "publish BodyState every N ticks");
  app.add_option("--device", device, "device profile: touch, omni, falcon, omega, none");
  app.add_option("--domain", domain, "DDS domain id")->check(CLI::Range(0, 231));
  app.add_option("--dds-config", dds_config,
                 "Cyclone DDS configuration file (default: CYCLONEDDS_URI), e.g. "
                 "config/cyclonedds.xml");
  app.add_option("--priority", priority, "SCHED_FIFO priority of the tick thread (0: none)")
      ->check(CLI::Range(0, 99));
  app.add_option("--cpu", cpu, "pin the tick thread to this CPU (-1: no)");
  app.add_flag("--mlock", mlock, "lock all memory (mlockall)");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");
  app.add_option("--log-commands", log_commands,
                 "write the commanded pose of every tool before every step to FILE, for "
                 "kudaku-sim --commands");
  app.add_option("--ticks", max_ticks, "stop after this many ticks (0: run until a signal)");
  CLI11_PARSE(app, argc, argv);

  // Command-line options are overrides of server.yaml, validated by the same loader.
  auto quote = [](const std::string& s) {
    std::string q = "\"";
    for (char ch : s) {
      if (ch == '"' || ch == '\\') q += '\\';
      q += ch;
    }
    return q + "\"";
  };
  if (scene) sets.push_back("scene=" + quote(*scene));
  if (period) sets.push_back("period=" + std::to_string(*period));
  if (state_every) sets.push_back("state_every=" + std::to_string(*state_every));
  if (device) sets.push_back("device.profile=" + *device);
  if (domain) sets.push_back("dds.domain=" + std::to_string(*domain));
  if (dds_config) sets.push_back("dds.config=" + quote(*dds_config));
  if (priority) sets.push_back("rt.priority=" + std::to_string(*priority));
  if (cpu) sets.push_back("rt.cpu=" + std::to_string(*cpu));
  if (mlock) sets.push_back("rt.mlock=true");
  if (log_level) sets.push_back("log_level=" + *log_level);

  config::ServerConfig cfg;
  haptics::DeviceProfile profile;
  server::LoadedScene loaded;
  try {
    cfg = config::load_server_config_file(config_path, sets);
    profile = server::make_profile(cfg.device);
    loaded = server::load_scene_for_device(cfg.scene, scene_sets, profile);
  } catch (const config::ConfigError& e) {
    std::cerr << "kudaku-server: " << e.what() << '\n';
    return kExitConfig;
  }
  spdlog::set_level(spdlog::level::from_str(cfg.log_level));
  spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  if (std::abs(cfg.period_s - loaded.desc.dt_s) > 1e-12) {
    spdlog::warn("period {} s differs from the scene's dt {} s: simulated time runs at {:.3g}x "
                 "real time", cfg.period_s, loaded.desc.dt_s, loaded.desc.dt_s / cfg.period_s);
  }
  spdlog::info("scene {} ({}): {} bodies, device {} (max force {} N, coupling {} N/m, {} N s/m)",
               loaded.desc.name, loaded.path, loaded.desc.bodies.size(), profile.name,
               profile.max_force_n, profile.coupling_stiffness_n_per_m,
               profile.coupling_damping_ns_per_m);

  std::FILE* command_log = nullptr;
  if (log_commands) {
    command_log = std::fopen(log_commands->c_str(), "w");
    if (command_log == nullptr) {
      std::cerr << "kudaku-server: cannot write " << *log_commands << ": " << std::strerror(errno)
                << '\n';
      return kExitConfig;
    }
  }

  if (cfg.rt.mlock) {
    if (const std::string w = rt::lock_memory(); !w.empty())
      spdlog::warn("{}", w);
    else
      spdlog::info("memory locked (mlockall)");
  }

  std::unique_ptr<dds::Domain> dds_domain;
  std::unique_ptr<dds::Participant> participant;
  std::unique_ptr<server::ServerLoop> loop;
  try {
    if (!cfg.dds.config_file.empty()) {
      dds_domain = std::make_unique<dds::Domain>(cfg.dds.domain_id,
                                                 dds::config_file_uri(cfg.dds.config_file));
      participant = std::make_unique<dds::Participant>(*dds_domain);
    } else {
      if (std::getenv("CYCLONEDDS_URI") == nullptr)
        spdlog::warn("neither --dds-config nor CYCLONEDDS_URI: Cyclone's defaults (first "
                     "interface, multicast), not the loopback deployment");
      participant = std::make_unique<dds::Participant>(cfg.dds.domain_id);
    }
    // The world of a large scene takes a while to build (and the step cost is calibrated): do it
    // on a helper thread so that a stop request meanwhile is honoured at once. Nothing has gone
    // to a device yet, so there is no force to zero.
    std::exception_ptr init_error;
    std::atomic<bool> built{false};
    std::thread builder([&] {
      try {
        loop = std::make_unique<server::ServerLoop>(cfg, profile, std::move(loaded), *participant);
      } catch (...) {
        init_error = std::current_exception();
      }
      built.store(true);
    });
    while (!built.load()) {
      if (g_stop.load()) {
        std::fprintf(stderr, "kudaku-server: stopped while building the scene\n");
        std::fflush(nullptr);
        std::_Exit(kExitOk);  // the builder cannot be interrupted; nothing else needs cleaning up
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    builder.join();
    if (init_error) std::rethrow_exception(init_error);
  } catch (const dds::DdsError& e) {
    std::cerr << "kudaku-server: DDS: " << e.what() << '\n';
    return kExitDds;
  } catch (const std::invalid_argument& e) {
    std::cerr << "kudaku-server: " << e.what() << '\n';
    return kExitConfig;
  }
  if (command_log != nullptr) loop->open_command_log(command_log);
  spdlog::info("LOAD_SCENE: scenes from {} (at most {} masses; the step budget is {:.0f} us at "
               "{:.3f} us a mass, {})",
               cfg.scenes.dir, cfg.scenes.max_masses, cfg.scenes.step_budget * cfg.period_s * 1e6,
               loop->control().step_ns_per_mass() * 1e-3,
               cfg.scenes.step_cost_per_mass_us > 0 ? "configured" : "measured at start");
  // The publisher, the control plane (and Cyclone's threads) exist before the tick thread raises
  // its priority, so they stay SCHED_OTHER.
  loop->start_worker();
  loop->start_control();

  rt::set_thread_name("kudaku-tick");
  if (const std::string w = rt::set_cpu_affinity(cfg.rt.cpu); !w.empty()) spdlog::warn("{}", w);
  if (const std::string w = rt::set_fifo_priority(cfg.rt.priority); !w.empty())
    spdlog::warn("{}", w);
  else if (cfg.rt.priority > 0)
    spdlog::info("tick thread at SCHED_FIFO priority {}", cfg.rt.priority);
  rt::prefault_stack();

  spdlog::info("running: domain {}, period {} ms, {} tools; Ctrl-C stops", cfg.dds.domain_id,
               cfg.period_s * 1e3, loop->world().model().tools.size());
  loop->run(g_stop, max_ticks);

  // Zero force first, from the tick's own thread, before anything that could take time.
  loop->stop_outputs();
  loop->stop_control();
  loop->stop_worker();
  int rc = kExitOk;
  if (command_log != nullptr) {
    const bool closed = std::fclose(command_log) == 0;  // the last buffered lines go out here
    if (!closed || loop->command_log_write_errors() != 0) {
      spdlog::error("command log {}: {} writes failed{}; it cannot replay this run", *log_commands,
                    loop->command_log_write_errors(), closed ? "" : ", and closing it failed");
      rc = kExitCommandLog;
    }
  }
  std::fprintf(stdout, "kudaku-server: %s\n", loop->summary().c_str());
  std::fflush(stdout);
  return rc;
}

}  // namespace
