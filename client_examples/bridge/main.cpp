// kudaku-bridge: serves kudaku's DDS topics and the derived scene channels to Foxglove (or any
// client of the Foxglove WebSocket protocol), live. docs/foxglove.md, "Live".
#include "bridge/bridge.hpp"
#include "kudaku_client/clock.hpp"
#include "kudaku_client/dds_options.hpp"
#include "kudaku_client/output.hpp"
#include "kudaku_client/signals.hpp"
#include "foxglove/scene_options_cli.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <cstdio>
#include <exception>
#include <string>

namespace {

using kudaku::bridge::BridgeStats;

nlohmann::json to_json(const BridgeStats& s, double seconds) {
  nlohmann::json topics = nlohmann::json::array(), clients = nlohmann::json::array();
  for (const auto& t : s.topics)
    topics.push_back({{"topic", t.topic},
                      {"taken", t.taken},
                      {"thinned", t.thinned},
                      {"lost", t.lost},
                      {"matched_writers", t.matched_writers}});
  for (const auto& c : s.clients)
    clients.push_back({{"id", c.id},
                       {"remote", c.remote},
                       {"connected", c.connected},
                       {"connected_s", c.connected_s},
                       {"subscriptions", c.subscriptions},
                       {"messages", c.messages},
                       {"bytes", c.bytes},
                       {"dropped", c.dropped},
                       {"refused", c.refused}});
  return {{"seconds", seconds},
          {"topics", topics},
          {"clients", clients},
          {"backlog_dropped", s.backlog_dropped},
          {"scene",
           {{"undecodable", s.scene.undecodable},
            {"states_unmatched", s.scene.states_unmatched},
            {"states_thinned", s.scene.states_thinned},
            {"springs_dropped", s.scene.springs_dropped},
            {"nonfinite", s.scene.nonfinite},
            {"generations", s.scene.generations}}}};
}

void print_summary(const BridgeStats& s, double seconds) {
  std::printf("kudaku-bridge: served %.1f s\n", seconds);
  std::printf("  %-26s %10s %10s %8s\n", "channel", "messages", "thinned", "lost");
  for (const auto& t : s.topics)
    std::printf("  %-26s %10llu %10llu %8llu\n", t.topic.c_str(),
                static_cast<unsigned long long>(t.taken),
                static_cast<unsigned long long>(t.thinned),
                static_cast<unsigned long long>(t.lost));
  std::printf("  %-4s %-22s %8s %6s %10s %12s %10s %8s\n", "id", "client", "seconds", "subs",
              "sent", "bytes", "dropped", "refused");
  for (const auto& c : s.clients)
    std::printf("  %-4llu %-22s %8.1f %6zu %10llu %12llu %10llu %8llu\n",
                static_cast<unsigned long long>(c.id), c.remote.c_str(), c.connected_s,
                c.subscriptions, static_cast<unsigned long long>(c.messages),
                static_cast<unsigned long long>(c.bytes),
                static_cast<unsigned long long>(c.dropped),
                static_cast<unsigned long long>(c.refused));
  if (s.clients.empty()) std::printf("  (no client connected)\n");
  if (s.backlog_dropped > 0)
    std::printf("  %llu messages dropped because the network thread fell behind\n",
                static_cast<unsigned long long>(s.backlog_dropped));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "kudaku-bridge: serves kudaku's DDS topics and the derived 3D scene channels over the "
      "Foxglove WebSocket protocol (docs/foxglove.md)"};
  app.footer("Exit codes: 0 done, 1 error, 3 DDS error (an entity refused by DDS Security included: the message names the topic, the identity and the permission).");
  kudaku::bridge::BridgeOptions opt;
  kudaku::client::DdsOptions dds;
  double duration = 0, client_buffer_mib = 8;
  bool no_scene = false, quiet = false;
  std::string json_path;
  app.add_option("--address", opt.address,
                 "Address to listen on (default 127.0.0.1: this machine only; 0.0.0.0 serves "
                 "every network the machine is on)");
  app.add_option("--port", opt.port, "TCP port (default 8765, Foxglove's default; 0: any free "
                                     "port, printed at start)");
  app.add_option("--topics", opt.topics,
                 "Serve only native topics matching this glob, as kudaku-record --topics. "
                 "Repeatable. Default: every kudaku topic");
  app.add_flag("--no-scene", no_scene,
               "Do not serve the derived scene channels (foxglove/bodies, foxglove/tools, "
               "foxglove/tf)");
  app.add_option("--scene-rate", opt.scene_options.rate_hz,
                 "Frames per second of simulated time of BodyState (native and derived) and of "
                 "the derived tool channels; 0: every sample (default 30)")
      ->check(CLI::Range(0.0, 1000.0));
  kudaku::foxglove::add_scene_draw_options(app, opt.scene_options);
  app.add_option("--client-buffer", client_buffer_mib,
                 "MiB a connection may have unsent before its messages are dropped (default 8)")
      ->check(CLI::Range(0.0625, 4096.0));
  app.add_option("--max-clients", opt.max_clients, "Connections at once (default 16)")
      ->check(CLI::Range(1, 1000));
  app.add_option("--duration", duration, "Stop after this many seconds (0: until Ctrl-C)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--json", json_path, "Write the summary as JSON to FILE, or - for stdout");
  app.add_flag("-q,--quiet", quiet, "No live status line");
  kudaku::client::add_dds_options(app, dds);
  CLI11_PARSE(app, argc, argv);
  opt.scene = !no_scene;
  opt.client_buffer_bytes = static_cast<std::size_t>(client_buffer_mib * (1 << 20));
  opt.backlog_bytes = std::max<std::size_t>(opt.backlog_bytes, 8 * opt.client_buffer_bytes);

  try {
    kudaku::client::install_stop_handlers();
    auto session = kudaku::client::open_dds(dds);
    kudaku::bridge::Bridge bridge(session->participant->handle(), opt);
    std::printf("kudaku-bridge: ws://%s:%u  (domain %d, %s; %zu channels%s)\n",
                opt.address.c_str(), static_cast<unsigned>(bridge.port()), dds.domain_id,
                session->config_source.c_str(), bridge.channels().size(),
                opt.scene ? ", scene included" : "");
    if (opt.address != "127.0.0.1" && opt.address != "::1" && opt.address != "localhost")
      std::fprintf(stderr,
                   "kudaku-bridge: listening on %s, not loopback: anyone who can reach this port "
                   "can watch the session (an SSH tunnel to 127.0.0.1 is the safer way; "
                   "docs/foxglove.md)\n",
                   opt.address.c_str());
    std::fflush(stdout);

    const bool live = !quiet && isatty(STDERR_FILENO) == 1;
    const int64_t start = kudaku::client::monotonic_ns();
    int64_t next_draw = start;
    while (!kudaku::client::stop_requested()) {
      const int64_t now = kudaku::client::monotonic_ns();
      if (duration > 0 && static_cast<double>(now - start) >= duration * 1e9) break;
      bridge.poll(DDS_MSECS(20));
      if (live && now >= next_draw) {
        const auto s = bridge.stats();
        std::uint64_t sent = 0, dropped = 0;
        int connected = 0;
        for (const auto& c : s.clients) {
          sent += c.messages;
          dropped += c.dropped;
          connected += c.connected ? 1 : 0;
        }
        std::fprintf(stderr, "\r\x1b[2K%.0f s  clients %d  sent %llu  dropped %llu",
                     static_cast<double>(now - start) * 1e-9, connected,
                     static_cast<unsigned long long>(sent),
                     static_cast<unsigned long long>(dropped));
        next_draw = now + 500'000'000;
      }
    }
    if (live) std::fprintf(stderr, "\n");
    bridge.stop();
    const double seconds = static_cast<double>(kudaku::client::monotonic_ns() - start) * 1e-9;
    const auto stats = bridge.stats();
    print_summary(stats, seconds);
    if (!json_path.empty() &&
        !kudaku::client::write_summary(json_path, to_json(stats, seconds).dump(2) + "\n"))
      return 1;
    return 0;
  } catch (const kudaku::dds::DdsError& e) {
    std::fprintf(stderr, "kudaku-bridge: DDS: %s\n", e.what());
    return 3;
  } catch (const kudaku::client::JoinError& e) {
    std::fprintf(stderr, "kudaku-bridge: DDS: %s\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kudaku-bridge: %s\n", e.what());
    return 1;
  }
}
