// kudaku-record: records kudaku's DDS topics into an MCAP file, or finishes a file whose
// recorder was killed (--recover). docs/recording.md.
#include "kudaku_client/control.hpp"
#include "kudaku_client/clock.hpp"
#include "kudaku_client/dds_options.hpp"
#include "kudaku_client/signals.hpp"
#include "recorder/recorder.hpp"

#include "mcap/compression.hpp"
#include "foxglove/scene_options_cli.hpp"

#include <CLI/CLI.hpp>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <ctime>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

namespace {

using kudaku::recorder::TopicStats;

std::string human_bytes(uint64_t b) {
  char s[32];
  if (b >= (1u << 20))
    std::snprintf(s, sizeof s, "%.1f MiB", static_cast<double>(b) / (1 << 20));
  else if (b >= 1024)
    std::snprintf(s, sizeof s, "%.1f KiB", static_cast<double>(b) / 1024);
  else
    std::snprintf(s, sizeof s, "%llu B", static_cast<unsigned long long>(b));
  return s;
}

std::string default_output() {
  char s[64];
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  localtime_r(&t, &tm);
  std::strftime(s, sizeof s, "kudaku-%Y%m%d-%H%M%S.mcap", &tm);
  return s;
}

// Redraws the live table on a terminal: moves the cursor back over the previous drawing.
void draw_progress(const std::vector<TopicStats>& topics, double seconds, uint64_t file_bytes,
                   int& lines_drawn) {
  if (lines_drawn > 0) std::fprintf(stderr, "\x1b[%dF", lines_drawn);
  int lines = 0;
  std::fprintf(stderr, "\x1b[2Krecording %.1f s, %s\n", seconds, human_bytes(file_bytes).c_str());
  ++lines;
  for (const auto& t : topics) {
    std::fprintf(stderr, "\x1b[2K  %-26s %10llu msgs %12s  writers %u%s\n", t.topic.c_str(),
                 static_cast<unsigned long long>(t.messages), human_bytes(t.bytes).c_str(),
                 t.matched_writers, (t.lost + t.rejected + t.gaps) ? "  DROPS" : "");
    ++lines;
  }
  lines_drawn = lines;
}

// "500M", "2G", "1.5GiB", "1048576": bytes, with K, M, G or T as powers of 1024.
std::string parse_size(const std::string& text, uint64_t& bytes) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    return "'" + text + "' is not a size (bytes, or a number with K, M, G or T)";
  }
  std::string unit = text.substr(used);
  for (auto& c : unit) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (unit.size() > 1 && unit.back() == 'B') unit.pop_back();
  if (unit.size() > 1 && unit.back() == 'I') unit.pop_back();
  double scale = 1;
  if (unit == "K") scale = 1024.0;
  else if (unit == "M") scale = 1024.0 * 1024;
  else if (unit == "G") scale = 1024.0 * 1024 * 1024;
  else if (unit == "T") scale = 1024.0 * 1024 * 1024 * 1024;
  else if (!unit.empty() && unit != "B")
    return "'" + text + "': unknown unit (K, M, G or T, powers of 1024)";
  const double b = v * scale;
  if (!(b >= 1024.0 * 1024) || b > 1e18) return "'" + text + "': at least 1M (and at most 1e18 bytes)";
  bytes = static_cast<uint64_t>(b);
  return {};
}

void print_summary(const kudaku::recorder::Recorder& recorder,
                   const std::vector<TopicStats>& topics, double seconds) {
  const auto files = recorder.files();
  uint64_t file_bytes = 0;
  for (const auto& f : files) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(f.path, ec);
    file_bytes += ec ? f.bytes : size;
  }
  if (files.size() == 1)
    std::printf("recorded %.2f s into %s (%s)\n", seconds, files.front().path.c_str(),
                human_bytes(file_bytes).c_str());
  else
    std::printf("recorded %.2f s into %zu files %s ... %s (%s)\n", seconds, files.size(),
                files.front().path.c_str(), files.back().path.c_str(),
                human_bytes(file_bytes).c_str());
  if (recorder.uncompressed_bytes() > 0)
    std::printf("chunks: %s of records in %s of file (%.2fx)\n",
                human_bytes(recorder.uncompressed_bytes()).c_str(),
                human_bytes(file_bytes).c_str(),
                static_cast<double>(recorder.uncompressed_bytes()) /
                    static_cast<double>(std::max<uint64_t>(file_bytes, 1)));
  if (files.size() > 1)
    for (const auto& f : files)
      std::printf("  part %s: %llu messages, %s\n", f.path.c_str(),
                  static_cast<unsigned long long>(f.messages), human_bytes(f.bytes).c_str());
  std::printf("  %-26s %10s %10s %12s %8s %8s %8s\n", "topic", "messages", "rate/s", "bytes",
              "lost", "rejected", "gaps");
  uint64_t total = 0, drops = 0;
  for (const auto& t : topics) {
    std::printf("  %-26s %10llu %10.1f %12s %8llu %8llu %8s\n", t.topic.c_str(),
                static_cast<unsigned long long>(t.messages),
                seconds > 0 ? static_cast<double>(t.messages) / seconds : 0.0,
                human_bytes(t.bytes).c_str(), static_cast<unsigned long long>(t.lost),
                static_cast<unsigned long long>(t.rejected),
                t.topic == kudaku_TOPIC_TOOL_INPUT || t.topic == kudaku_TOPIC_SIM_STATUS
                    ? std::to_string(t.gaps).c_str()
                    : "-");
    total += t.messages;
    drops += t.lost + t.rejected + t.gaps;
  }
  std::printf("  total %llu messages (%.1f/s), drops %llu\n",
              static_cast<unsigned long long>(total),
              seconds > 0 ? static_cast<double>(total) / seconds : 0.0,
              static_cast<unsigned long long>(drops));
}

// The derived scene channels (docs/foxglove.md), after the native table.
void print_scene_summary(const kudaku::recorder::Recorder& recorder, double seconds) {
  std::printf("  derived scene channels (Foxglove schemas):\n");
  for (const auto& c : recorder.scene_stats())
    std::printf("  %-26s %10llu %10.1f %12s  %s\n", c.topic.c_str(),
                static_cast<unsigned long long>(c.messages),
                seconds > 0 ? static_cast<double>(c.messages) / seconds : 0.0,
                human_bytes(c.bytes).c_str(), c.type.c_str());
}

int recover(const std::vector<std::string>& files,
            const kudaku::recorder::mcap::WriterOptions& options) {
  const auto r = kudaku::recorder::mcap::recover_mcap(files[0], files[1], options);
  std::printf("recovered %s -> %s: %llu messages, %llu channels, %llu schemas from %llu chunks; "
              "%llu of %llu bytes were complete records%s\n",
              files[0].c_str(), files[1].c_str(), static_cast<unsigned long long>(r.messages),
              static_cast<unsigned long long>(r.channels),
              static_cast<unsigned long long>(r.schemas),
              static_cast<unsigned long long>(r.chunks),
              static_cast<unsigned long long>(r.used_bytes),
              static_cast<unsigned long long>(r.input_bytes),
              r.was_complete ? " (the input was already complete)" : "");
  return 0;
}

// --reset and --snapshot: waits (recording meanwhile) until the server's writers of every
// recorded topic the verifier needs are matched, so nothing of the new generation (or after the
// snapshot) is missed, then sends the request.
void ask_server(const kudaku::dds::Participant& participant, kudaku::recorder::Recorder& recorder,
                double wait_s, kudaku_ControlCommand command) {
  const char* option = command == kudaku_CONTROL_RESET ? "--reset" : "--snapshot";
  kudaku::client::ControlClient control(participant, kudaku::client::unique_client_id("record"));
  const int64_t deadline =
      kudaku::client::monotonic_ns() + static_cast<int64_t>(wait_s * 1e9);
  auto ready = [&] {
    if (!control.server_matched()) return false;
    for (const auto& t : recorder.stats())
      if ((t.topic == kudaku_TOPIC_SIM_STATUS || t.topic == kudaku_TOPIC_TOOL_INPUT ||
           t.topic == kudaku_TOPIC_SCENE_INFO ||
           (command == kudaku_CONTROL_SNAPSHOT && t.topic == kudaku_TOPIC_WORLD_SNAPSHOT)) &&
          t.matched_writers == 0)
        return false;
    return true;
  };
  while (!ready()) {
    if (kudaku::client::stop_requested()) return;
    if (kudaku::client::monotonic_ns() > deadline)
      throw std::runtime_error(std::string(option) + ": no kudaku-server matched within " +
                               std::to_string(wait_s) + " s (is one running on this domain?)");
    recorder.poll(DDS_MSECS(20));
  }
  // Matching is per endpoint pair; give discovery a moment to finish the rest of the topics the
  // recording holds (ToolFeedback, BodyState, ...), still recording.
  const int64_t settle = kudaku::client::monotonic_ns() + 200'000'000;
  while (kudaku::client::monotonic_ns() < settle) recorder.poll(DDS_MSECS(20));
  const auto reply = control.request(command, {}, {}, 5.0, [&] { recorder.poll(0); });
  if (!reply.ok)
    throw std::runtime_error(std::string(option) + ": the server refused: " + reply.message);
  if (command == kudaku_CONTROL_RESET)
    std::fprintf(stderr, "kudaku-record: server reset: generation %u starts now (%s)\n",
                 reply.generation, reply.message.c_str());
  else
    std::fprintf(stderr,
                 "kudaku-record: server snapshot: the recording verifies from tick %llu of "
                 "generation %u on\n",
                 static_cast<unsigned long long>(reply.effective_tick), reply.generation);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kudaku-record: records kudaku DDS topics into an MCAP file (docs/recording.md)"};
  app.footer("Exit codes: 0 done, 1 error, 2 a bad option value, 3 DDS error (an entity refused by DDS Security included: the message names the topic, the identity and the permission).");
  std::vector<std::string> patterns;
  std::string output;
  double duration = 0;
  bool quiet = false;
  bool reset = false, snapshot = false;
  double reset_wait = 10.0;
  std::vector<std::string> recover_files;
  kudaku::recorder::SceneRecording scene;
  kudaku::recorder::mcap::WriterOptions writer;
  std::string compression = "zstd", split_size;
  double split_duration = 0;
  int level = -1000;
  kudaku::client::DdsOptions dds;
  app.add_option("--topics", patterns,
                 "Record only topics matching this glob, on the full name (kudaku/Tool*) or the "
                 "name without kudaku/ (Sim*). Repeatable. Default: every kudaku topic");
  app.add_option("-o,--output", output,
                 "MCAP file to write (default kudaku-<date>-<time>.mcap); with --split-size or "
                 "--split-duration the name the parts are numbered from (NAME-0000.mcap, ...)");
  app.add_option("--compression", compression,
                 "Chunk compression: zstd (default), lz4 (faster, larger) or none")
      ->check(CLI::IsMember({"zstd", "lz4", "none"}));
  app.add_option("--compression-level", level,
                 "Compression level (zstd 1-19, default 3; lz4 0-12, default 0)");
  app.add_option("--split-size", split_size,
                 "Start a new numbered file once one holds this much: bytes, or with K, M, G, T "
                 "(powers of 1024), at least 1M; each file is a complete MCAP file");
  app.add_option("--split-duration", split_duration,
                 "Start a new numbered file once one spans this many seconds")
      ->check(CLI::PositiveNumber);
  app.add_option("--duration", duration, "Stop after this many seconds (0: until Ctrl-C)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("-q,--quiet", quiet, "No live display");
  auto* reset_flag = app.add_flag(
      "--reset", reset,
      "Once the server's topics are matched, ask it to reset its scene (CONTROL_RESET), so the "
      "recording holds a generation from its tick 0 and kudaku-sim --verify can re-simulate it");
  app.add_flag("--snapshot", snapshot,
               "Once the server's topics are matched, ask it for a WorldSnapshot "
               "(CONTROL_SNAPSHOT), so kudaku-sim --verify re-simulates the running generation from "
               "there on, without restarting it (the server also writes one every snapshot_every "
               "seconds)")
      ->excludes(reset_flag);
  app.add_option("--reset-wait", reset_wait,
                 "With --reset or --snapshot: seconds to wait for a server before giving up "
                 "(default 10)")
      ->check(CLI::PositiveNumber);
  app.add_option("--recover", recover_files,
                 "IN.mcap OUT.mcap: finish a file whose recorder was killed, keeping every "
                 "complete record, and exit")
      ->expected(2);
  bool no_scene = false;
  app.add_flag("--no-scene", no_scene,
               "Do not write the derived scene channels (foxglove/bodies, foxglove/tools, "
               "foxglove/tf: the bodies, the tool force and the tool frame in Foxglove's "
               "SceneUpdate and FrameTransform, for its 3D panel; docs/foxglove.md)");
  app.add_option("--scene-rate", scene.options.rate_hz,
                 "Frames per second of simulated time in the derived scene channels; 0: one per "
                 "BodyState (default 30). The native topics are recorded whole")
      ->check(CLI::Range(0.0, 1000.0));
  kudaku::foxglove::add_scene_draw_options(app, scene.options);
  kudaku::client::add_dds_options(app, dds);
  CLI11_PARSE(app, argc, argv);
  scene.enabled = !no_scene;
  writer.compression = *kudaku::mcap::parse_compression(compression);
  if (level != -1000) {
    const auto [lo, hi] = kudaku::mcap::level_range(writer.compression);
    if (level < lo || level > hi) {
      std::fprintf(stderr, "kudaku-record: --compression-level %d: %s takes %d to %d\n", level,
                   compression.c_str(), lo, hi);
      return 2;
    }
    writer.compression_level = level;
  }
  if (!split_size.empty()) {
    const std::string bad = parse_size(split_size, writer.split_bytes);
    if (!bad.empty()) {
      std::fprintf(stderr, "kudaku-record: --split-size %s\n", bad.c_str());
      return 2;
    }
  }
  writer.split_duration_ns = static_cast<uint64_t>(split_duration * 1e9);

  try {
    if (!recover_files.empty()) return recover(recover_files, writer);
    if (output.empty()) output = default_output();

    kudaku::client::install_stop_handlers();
    auto session = kudaku::client::open_dds(dds);
    kudaku::recorder::Recorder recorder(session->participant->handle(), patterns, output, writer,
                                        scene);
    std::fprintf(stderr, "kudaku-record: domain %d (%s), writing %s (%s chunks)\n",
                 dds.domain_id, session->config_source.c_str(),
                 recorder.files().front().path.c_str(), compression.c_str());
    if (scene.enabled && !recorder.scene_enabled())
      std::fprintf(stderr,
                   "kudaku-record: no derived scene channels: they need kudaku/BodyTopology and "
                   "kudaku/BodyState among the recorded topics\n");

    if (reset) ask_server(*session->participant, recorder, reset_wait, kudaku_CONTROL_RESET);
    if (snapshot) ask_server(*session->participant, recorder, reset_wait, kudaku_CONTROL_SNAPSHOT);

    const bool live = !quiet && isatty(STDERR_FILENO) == 1;
    const int64_t start = kudaku::client::monotonic_ns();
    int64_t next_draw = start;
    int lines = 0;
    while (!kudaku::client::stop_requested()) {
      const int64_t now = kudaku::client::monotonic_ns();
      if (duration > 0 && static_cast<double>(now - start) >= duration * 1e9) break;
      recorder.poll(DDS_MSECS(20));
      if (live && now >= next_draw) {
        draw_progress(recorder.stats(), static_cast<double>(now - start) * 1e-9,
                      recorder.file_bytes(), lines);
        next_draw = now + 500'000'000;
      }
    }
    recorder.poll(0);  // what arrived during the last wait
    const double seconds =
        static_cast<double>(kudaku::client::monotonic_ns() - start) * 1e-9;
    recorder.close();
    auto stats = recorder.stats();
    if (live) draw_progress(stats, seconds, recorder.file_bytes(), lines);
    print_summary(recorder, stats, seconds);
    if (recorder.scene_enabled()) print_scene_summary(recorder, seconds);
    return 0;
  } catch (const kudaku::dds::DdsError& e) {
    std::fprintf(stderr, "kudaku-record: DDS: %s\n", e.what());
    return 3;
  } catch (const kudaku::client::JoinError& e) {
    std::fprintf(stderr, "kudaku-record: DDS: %s\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kudaku-record: %s\n", e.what());
    return 1;
  }
}
