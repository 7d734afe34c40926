// kudaku-sim: the offline runner. Loads a scene, steps it as fast as the machine allows, shows
// progress on a terminal and prints a human summary and, on request, a JSON summary.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "app/verify.hpp"
#include "mcap/reader.hpp"
#include "common/state_hash.hpp"
#include "common/stats.hpp"
#include "config/scene_loader.hpp"
#include "core/world.hpp"
#ifdef KUDAKU_HAVE_RENDER
#include "render/render_world.hpp"
#endif

namespace {

std::atomic<bool> g_interrupted{false};

void on_sigint(int) { g_interrupted.store(true); }

struct Options {
  std::string scene_path;
  double duration_s = -1.0;
  std::vector<std::string> overrides;
  std::string json_path;
  bool quiet = false;
  bool list_paths = false;
  std::string commands_path;
  std::string verify_path;                // what the user gave, for messages
  std::vector<std::string> verify_paths;  // the file, or the parts of a split recording
  int threads = 1;
  long long verify_generation = -1;
  // --from-snapshot: start from a recorded WorldSnapshot.
  std::vector<std::string> from_snapshot;
  long long from_tick = -1;
  std::string scenes_dir;  // --scenes-dir: where a recorded scene's mesh files are
  // --snapshot: PNG images of the run.
  std::string snapshot_dir;
  double snapshot_every_s = -1.0;
  double sample_every_s = -1.0;  // --sample-every: time series in the JSON summary
  std::vector<double> snapshot_at_s;
  std::string snapshot_size = "800x600";
  std::string snapshot_view = "35,25";
  std::vector<std::string> snapshot_draw{"wire"};
};

// The ticks to draw: at --snapshot-at's times, or every --snapshot-every seconds from 0 (and
// the last tick), or by default the first and the last tick. Sorted, unique.
std::vector<std::uint64_t> snapshot_ticks(const Options& opt, double dt, std::uint64_t steps) {
  std::vector<std::uint64_t> ticks;
  auto to_tick = [dt](double t) { return static_cast<std::uint64_t>(std::llround(t / dt)); };
  if (!opt.snapshot_at_s.empty()) {
    for (double t : opt.snapshot_at_s) {
      const std::uint64_t k = to_tick(t);
      if (k > steps) {
        std::cerr << "kudaku-sim: --snapshot-at " << t << " s is past the end of the run ("
                  << steps * dt << " s); skipped\n";
        continue;
      }
      ticks.push_back(k);
    }
  } else if (opt.snapshot_every_s > 0.0) {
    const std::uint64_t every = std::max<std::uint64_t>(1, to_tick(opt.snapshot_every_s));
    for (std::uint64_t k = 0; k <= steps; k += every) ticks.push_back(k);
    ticks.push_back(steps);
  } else {
    ticks = {0, steps};
  }
  std::sort(ticks.begin(), ticks.end());
  ticks.erase(std::unique(ticks.begin(), ticks.end()), ticks.end());
  return ticks;
}

// Parse "WxH" and "az,el".
bool parse_size(const std::string& s, int& w, int& h) {
  char x = 0, extra = 0;
  return std::sscanf(s.c_str(), "%d%c%d%c", &w, &x, &h, &extra) == 3 && (x == 'x' || x == 'X') &&
         w > 0 && h > 0 && w <= 16384 && h <= 16384;
}
bool parse_view(const std::string& s, double& az, double& el) {
  char extra = 0;
  return std::sscanf(s.c_str(), "%lf,%lf%c", &az, &el, &extra) == 2 && std::isfinite(az) &&
         el >= -90.0 && el <= 90.0;
}

// A command log of kudaku-server --log-commands: the scene overrides it ran with and, per tick,
// the commanded pose of each tool before that step.
struct CommandLog {
  std::vector<std::string> overrides;
  struct Entry {
    std::uint64_t tick;
    std::uint32_t tool;
    double p[3];
    double q[4];
  };
  std::vector<Entry> entries;  // in file order (ascending tick)
  std::uint64_t ticks = 0;     // last tick + 1
};

bool read_command_log(const std::string& path, CommandLog& log, std::string& error) {
  std::ifstream f(path);
  if (!f) {
    error = path + ": cannot open";
    return false;
  }
  std::string line;
  for (int line_no = 1; std::getline(f, line); ++line_no) {
    if (line.empty() || line[0] == '#') {
      if (line.rfind("# dropped", 0) == 0) {
        error = path + ":" + std::to_string(line_no) + ": the server dropped records; not replayable";
        return false;
      }
      continue;
    }
    if (line.rfind("set ", 0) == 0) {
      log.overrides.push_back(line.substr(4));
      continue;
    }
    if (line.rfind("scene ", 0) == 0 || line.rfind("tools ", 0) == 0) continue;
    CommandLog::Entry e{};
    unsigned long long tick = 0;
    unsigned tool = 0, engaged = 0;
    if (std::sscanf(line.c_str(), "%llu %u %u %lf %lf %lf %lf %lf %lf %lf", &tick, &tool, &engaged,
                    &e.p[0], &e.p[1], &e.p[2], &e.q[0], &e.q[1], &e.q[2], &e.q[3]) != 10) {
      error = path + ":" + std::to_string(line_no) + ": expected 'tick tool engaged px py pz qw qx qy qz'";
      return false;
    }
    e.tick = tick;
    e.tool = tool;
    if (!log.entries.empty() && e.tick < log.entries.back().tick) {
      error = path + ":" + std::to_string(line_no) + ": ticks must not decrease";
      return false;
    }
    log.entries.push_back(e);
    log.ticks = e.tick + 1;
  }
  return true;
}

void print_progress(const std::string& name, double t, double total, double last_us, bool final) {
  const int width = 30;
  const double frac = total > 0 ? std::min(1.0, t / total) : 1.0;
  const int filled = static_cast<int>(frac * width);
  std::fprintf(stderr, "\r%s  [%.*s%*s] %5.1f%%  t = %.3f / %.3f s  step %.0f us", name.c_str(),
               filled, "##############################", width - filled, "", 100.0 * frac, t, total,
               last_us);
  if (final) std::fputc('\n', stderr);
  std::fflush(stderr);
}

int run_verify(const Options& opt) {
  using namespace kudaku;
  server::VerifyOptions vo;
  vo.threads = opt.threads;
  vo.scenes_dir = opt.scenes_dir;
  if (opt.verify_generation >= 0) vo.generation = static_cast<std::uint32_t>(opt.verify_generation);
  const bool show_progress = !opt.quiet && isatty(STDERR_FILENO);
  if (show_progress)
    vo.progress = [](std::uint64_t done, std::uint64_t total) {
      std::fprintf(stderr, "\r  verifying: tick %llu of %llu", static_cast<unsigned long long>(done),
                   static_cast<unsigned long long>(total));
    };
  server::VerifyReport report;
  const auto start = std::chrono::steady_clock::now();
  try {
    report = server::verify_recording(mcap::session_files(opt.verify_paths), vo);
  } catch (const std::exception& e) {
    if (show_progress) std::fputc('\n', stderr);
    std::cerr << "kudaku-sim: --verify: " << e.what() << '\n';
    return 2;
  }
  if (show_progress) std::fputs("\r\x1b[2K", stderr);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  auto verdict = [](server::VerifyOutcome o) {
    return o == server::VerifyOutcome::kMatch      ? "match"
           : o == server::VerifyOutcome::kMismatch ? "mismatch"
                                                   : "incomplete";
  };
  auto hex = [](std::uint64_t v) {
    char b[24];
    std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
    return std::string(b);
  };
  std::uint64_t simulated = 0;
  for (const server::VerifyResult& r : report.generations) simulated += r.ticks_simulated;
  if (!opt.quiet) {
    std::printf("kudaku-sim --verify %s: %s\n", opt.verify_path.c_str(),
                verdict(report.outcome));
    if (!report.message.empty()) std::printf("  %s\n", report.message.c_str());
    for (const server::VerifyResult& r : report.generations)
      std::printf("  generation %u (%s): %s: %s\n", r.generation, r.scene_path.c_str(),
                  verdict(r.outcome), r.message.c_str());
    for (std::uint32_t g : report.partial_generations)
      std::printf("  generation %u: not recorded from its tick 0 nor from a WorldSnapshot, not "
                  "verified\n", g);
    if (report.truncated_file)
      std::printf("  (the file was cut, as by a killed recorder: only its complete records were "
                  "read)\n");
    for (const std::string& w : report.warnings) std::printf("  warning: %s\n", w.c_str());
    std::printf("  %.2f s, %.0f ticks/s; %llu messages from %zu file%s\n", seconds,
                seconds > 0 ? static_cast<double>(simulated) / seconds : 0.0,
                static_cast<unsigned long long>(report.messages_read), report.files,
                report.files == 1 ? "" : "s");
  }
  if (!opt.json_path.empty()) {
    nlohmann::json gens = nlohmann::json::array();
    std::uint64_t compared = 0;
    for (const server::VerifyResult& r : report.generations) {
      nlohmann::json g = {{"generation", r.generation},
                          {"scene", r.scene_path},
                          {"result", verdict(r.outcome)},
                          {"message", r.message},
                          {"ticks_simulated", r.ticks_simulated},
                          {"ticks_compared", r.ticks_compared},
                          {"statuses_missing", r.statuses_missing},
                          {"start_tick", r.start_tick},
                          {"from_snapshot", r.from_snapshot},
                          {"snapshots", r.snapshots},
                          {"gaps", r.gaps},
                          {"ticks_skipped", r.ticks_skipped}};
      if (r.outcome == server::VerifyOutcome::kMismatch) {
        g["first_difference_tick"] = r.first_difference_tick;
        g["recorded_hash"] = hex(r.recorded_hash);
        g["simulated_hash"] = hex(r.simulated_hash);
      }
      compared += r.ticks_compared;
      gens.push_back(g);
    }
    nlohmann::json j = {{"file", opt.verify_path},
                        {"result", verdict(report.outcome)},
                        {"ticks_simulated", simulated},
                        {"ticks_compared", compared},
                        {"generations", gens},
                        {"partial_generations", report.partial_generations},
                        {"truncated_file", report.truncated_file},
                        {"files", report.files},
                        {"messages_read", report.messages_read},
                        {"reader_peak_bytes", report.reader_peak_bytes},
                        {"seconds", seconds}};
    if (!report.message.empty()) j["message"] = report.message;
    if (const server::VerifyResult* f = report.first_failure()) {
      j["first_failure_generation"] = f->generation;
      if (f->outcome == server::VerifyOutcome::kMismatch)
        j["first_difference_tick"] = f->first_difference_tick;
    }
    if (opt.json_path == "-") {
      std::cout << j.dump() << '\n';
    } else {
      std::ofstream out(opt.json_path);
      out << j.dump(2) << '\n';
      if (!out) {
        std::cerr << "kudaku-sim: cannot write " << opt.json_path << '\n';
        return 1;
      }
    }
  }
  return report.outcome == server::VerifyOutcome::kMatch      ? 0
         : report.outcome == server::VerifyOutcome::kMismatch ? 4
                                                              : 5;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace kudaku;
  Options opt;
  CLI::App app{
      "kudaku-sim: run a scene offline, as fast as the machine allows, and summarize what happened\n"
      "to each body (yielded and broken springs, fragments, outcome class) and how long the steps\n"
      "took. Exit codes: 0 done, 1 usage, 2 scene or file error, 3 the state became non-finite,\n"
      "4 --verify: a tick differs, 5 --verify: the recording cannot be verified, 130 "
      "interrupted."};
  app.add_option("scene", opt.scene_path, "scene file (YAML), e.g. config/scenes/drop.yaml");
  app.add_option("--duration", opt.duration_s, "simulated seconds to run (default: the scene's)")
      ->check(CLI::Range(0.0, 86400.0));
  app.add_option("--set", opt.overrides,
                 "override a scene value by its path, e.g. --set materials.ball.yield_ratio=1.05 "
                 "(repeatable; --paths lists them)");
  app.add_option("--threads", opt.threads,
                 "threads that step the world (default 1); bit-identical results for any value, "
                 "and scenes of fewer than 1000 masses step on one thread anyway")
      ->check(CLI::Range(1, 8));
  app.add_option("--json", opt.json_path, "write the JSON summary to FILE, or - for stdout");
  app.add_flag("--quiet,-q", opt.quiet, "no progress display and no human summary");
  app.add_option("--sample-every", opt.sample_every_s,
                 "add a time series to the JSON summary: every SECONDS of simulated time (and at "
                 "0), each body's centre of mass and broken / yielded fractions, and the kinetic "
                 "and elastic energy")
      ->check(CLI::PositiveNumber);
  app.add_flag("--paths", opt.list_paths, "list the scene paths that --set accepts and exit");
  app.add_option("--commands", opt.commands_path,
                 "feed the per-tick tool poses of a kudaku-server --log-commands FILE into the "
                 "world (with its scene overrides); the default duration is the file's ticks");
  auto* verify = app.add_option(
                        "--verify", opt.verify_paths,
                        "re-simulate a kudaku-record FILE.mcap: its scene (SceneInfo) from the "
                        "tool inputs the server applied (ToolInput), comparing every tick's state "
                        "hash with the recorded SimStatus; reports the first tick that differs. "
                        "The parts of a split recording (several files, or its -o name) are "
                        "verified as one session")
                    ->group("Verification");
  auto* from_snapshot =
      app.add_option("--from-snapshot", opt.from_snapshot,
                     "start from a WorldSnapshot of a kudaku-record FILE.mcap (or the parts of a "
                     "split recording): its scene and its exact state, the first one in the file "
                     "or --from-tick's; give no scene file (--set still applies)")
          ->excludes(verify)
          ->group("Verification");
  app.add_option("--from-tick", opt.from_tick,
                 "with --from-snapshot: the tick of the snapshot to start from (default: the "
                 "first one)")
      ->check(CLI::Range(0LL, 9223372036854775807LL))
      ->needs(from_snapshot)
      ->group("Verification");
  app.add_option("--scenes-dir", opt.scenes_dir,
                 "with --verify or --from-snapshot: read the recorded scene's mesh files relative "
                 "to DIR joined with the recorded scene path's directory (a LOAD_SCENE scene: the "
                 "server's scenes.dir); default: the recorded path as it is")
      ->group("Verification");
  app.add_option("--generation", opt.verify_generation,
                 "with --verify: the scene generation to verify (default: every one "
                 "recorded from its tick 0 or from a WorldSnapshot); with --from-snapshot: the "
                 "generation of the snapshot")
      ->check(CLI::Range(0LL, 4294967295LL))
      ->group("Verification");
  auto* snap = app.add_option("--snapshot", opt.snapshot_dir,
                               "write PNG images of the run into DIR (created if missing), named "
                               "SCENE_tT.TTT.png; by default at the start and the end")
                   ->group("Snapshots");
  auto* snap_every = app.add_option("--snapshot-every", opt.snapshot_every_s,
                                    "draw every SECONDS of simulated time (and the last step)")
                         ->check(CLI::PositiveNumber)
                         ->needs(snap)
                         ->group("Snapshots");
  app.add_option("--snapshot-at", opt.snapshot_at_s, "draw at these simulated times, e.g. 0,0.1,0.25")
      ->delimiter(',')
      ->check(CLI::NonNegativeNumber)
      ->needs(snap)
      ->excludes(snap_every)
      ->group("Snapshots");
  app.add_option("--snapshot-size", opt.snapshot_size, "image size WxH (default 800x600)")
      ->needs(snap)
      ->group("Snapshots");
  app.add_option("--snapshot-view", opt.snapshot_view,
                 "camera azimuth,elevation in degrees (default 35,25; z is up)")
      ->needs(snap)
      ->group("Snapshots");
  app.add_option("--snapshot-draw", opt.snapshot_draw,
                 "wire: springs and masses (the paper's drawing, the default); solid: the body "
                 "surfaces lit, crack faces amber, yielded material tinted red (files "
                 "SCENE_tT.TTT_solid.png); both: the wire frame over the solids (_both.png); "
                 "several, comma-separated, write one file each (e.g. wire,solid)")
      ->delimiter(',')
      ->check(CLI::IsMember({"wire", "solid", "both"}))
      ->needs(snap)
      ->group("Snapshots");
  CLI11_PARSE(app, argc, argv);

  if (opt.list_paths) {
    for (const std::string& line : config::scene_paths_help()) std::cout << line << '\n';
    return 0;
  }
  for (const std::string& p : opt.verify_paths)
    opt.verify_path += (opt.verify_path.empty() ? "" : " ") + p;
  if (!opt.verify_paths.empty()) {
    if (!opt.scene_path.empty() || !opt.overrides.empty() || !opt.commands_path.empty()) {
      std::cerr << "kudaku-sim: --verify takes its scene and inputs from the recording; give no "
                   "scene file, --set or --commands with it\n";
      return 1;
    }
    return run_verify(opt);
  }
  if (opt.verify_generation >= 0 && opt.from_snapshot.empty()) {
    std::cerr << "kudaku-sim: --generation needs --verify or --from-snapshot\n";
    return 1;
  }
  // --from-snapshot: the scene and the state from a recorded WorldSnapshot.
  std::optional<server::RecordedSnapshot> snapshot;
  if (!opt.from_snapshot.empty()) {
    if (!opt.scene_path.empty()) {
      std::cerr << "kudaku-sim: --from-snapshot takes its scene from the snapshot; give no scene "
                   "file with it\n";
      return 1;
    }
    try {
      snapshot = server::read_snapshot(
          mcap::session_files(opt.from_snapshot),
          opt.from_tick >= 0 ? std::optional<std::uint64_t>(static_cast<std::uint64_t>(opt.from_tick))
                             : std::nullopt,
          opt.verify_generation >= 0
              ? std::optional<std::uint32_t>(static_cast<std::uint32_t>(opt.verify_generation))
              : std::nullopt);
    } catch (const std::exception& e) {
      std::cerr << "kudaku-sim: --from-snapshot: " << e.what() << '\n';
      return 2;
    }
    opt.scene_path = snapshot->data.scene.path;
  }
  if (opt.scene_path.empty()) {
    std::cerr << "kudaku-sim: a scene file is required (see --help)\n";
    return 1;
  }
  const bool snapshots = !opt.snapshot_dir.empty();
  int snap_width = 0, snap_height = 0;
  double snap_azimuth = 0.0, snap_elevation = 0.0;
  if (snapshots) {
    if (!parse_size(opt.snapshot_size, snap_width, snap_height)) {
      std::cerr << "kudaku-sim: --snapshot-size: expected WxH, e.g. 800x600\n";
      return 1;
    }
    if (!parse_view(opt.snapshot_view, snap_azimuth, snap_elevation)) {
      std::cerr << "kudaku-sim: --snapshot-view: expected azimuth,elevation in degrees, e.g. 35,25\n";
      return 1;
    }
#ifndef KUDAKU_HAVE_RENDER
    std::cerr << "kudaku-sim: --snapshot: this build has no renderer (kudaku_render, cairo)\n";
    return 1;
#endif
    std::error_code ec;
    std::filesystem::create_directories(opt.snapshot_dir, ec);
    if (ec || !std::filesystem::is_directory(opt.snapshot_dir)) {
      std::cerr << "kudaku-sim: --snapshot: cannot create directory " << opt.snapshot_dir << '\n';
      return 1;
    }
  }
#ifdef KUDAKU_HAVE_RENDER
  render::RenderOptions snap_opt;
  snap_opt.width = snap_width;
  snap_opt.height = snap_height;
  snap_opt.camera.azimuth_deg = snap_azimuth;
  snap_opt.camera.elevation_deg = snap_elevation;
#endif

  CommandLog command_log;
  if (!opt.commands_path.empty()) {
    std::string error;
    if (!read_command_log(opt.commands_path, command_log, error)) {
      std::cerr << "kudaku-sim: " << error << '\n';
      return 2;
    }
    // The server's overrides first, the user's after them (they win).
    command_log.overrides.insert(command_log.overrides.end(), opt.overrides.begin(),
                                 opt.overrides.end());
    opt.overrides = command_log.overrides;
  }

  core::SceneDesc scene;
  try {
    if (snapshot) {
      // The server's overrides first, the user's after them (they win).
      std::vector<std::string> overrides = snapshot->data.scene.overrides;
      overrides.insert(overrides.end(), opt.overrides.begin(), opt.overrides.end());
      scene = config::load_scene_string(
          snapshot->data.scene.yaml, snapshot->data.scene.path, overrides,
          server::recorded_scene_files(opt.scenes_dir, snapshot->data.scene.path));
    } else {
      scene = config::load_scene_file(opt.scene_path, opt.overrides);
    }
  } catch (const config::ConfigError& e) {
    std::cerr << "kudaku-sim: " << e.what() << '\n';
    return 2;
  }
  // Open the JSON file before the run, so a long run is not lost to an unwritable path.
  std::ofstream json_file;
  if (!opt.json_path.empty() && opt.json_path != "-") {
    json_file.open(opt.json_path);
    if (!json_file) {
      std::cerr << "kudaku-sim: cannot write " << opt.json_path << " (nothing was run)\n";
      return 1;
    }
  }
  const double duration =
      opt.duration_s >= 0.0          ? opt.duration_s
      : opt.commands_path.empty()    ? scene.duration_s
                                     : static_cast<double>(command_log.ticks) * scene.dt_s;
  const auto steps = static_cast<std::uint64_t>(std::llround(duration / scene.dt_s));

  core::WorldOptions world_options;
  world_options.threads = opt.threads;
  std::unique_ptr<core::World> world_ptr;
  try {
    world_ptr = std::make_unique<core::World>(scene, world_options);
  } catch (const std::invalid_argument& e) {
    std::cerr << "kudaku-sim: " << opt.scene_path << ": " << e.what() << '\n';
    return 2;
  }
  core::World& world = *world_ptr;
  if (snapshot) {
    const server::WorldSnapshotData& d = snapshot->data;
    try {
      world.set_state(d.state);
    } catch (const std::invalid_argument& e) {
      std::cerr << "kudaku-sim: --from-snapshot: " << snapshot->file << ": WorldSnapshot of tick "
                << d.tick << " at log time " << snapshot->log_time << " does not fit its scene "
                << d.scene.path << ": " << e.what() << '\n';
      return 2;
    }
    const std::uint64_t restored = state_hash(world.state());
    if (restored != d.state_hash) {
      std::cerr << "kudaku-sim: --from-snapshot: the restored world hashes to " << hash_hex(restored)
                << ", the snapshot to " << hash_hex(d.state_hash) << '\n';
      return 2;
    }
    if (!opt.quiet)
      std::fprintf(opt.json_path == "-" ? stderr : stdout,
                   "%s: from the WorldSnapshot of tick %llu (generation %u) in %s: restored, state "
                   "hash %s as recorded\n",
                   scene.name.c_str(), static_cast<unsigned long long>(d.tick), d.generation,
                   snapshot->file.c_str(), hash_hex(restored).c_str());
  }
  const std::uint64_t start_tick = world.state().tick;
  for (const CommandLog::Entry& e : command_log.entries) {
    if (e.tool >= world.model().tools.size()) {
      std::cerr << "kudaku-sim: " << opt.commands_path << ": tool " << e.tool
                << " does not exist in this scene\n";
      return 2;
    }
  }
  std::size_t next_command = 0;
  while (next_command < command_log.entries.size() && command_log.entries[next_command].tick < start_tick)
    ++next_command;  // from a snapshot: the poses before it are in its state already

  // Snapshots: drawn before step 0 and after the steps that reach one of the ticks.
  std::vector<std::uint64_t> snap_ticks;
  if (snapshots) snap_ticks = snapshot_ticks(opt, scene.dt_s, steps);
  for (std::uint64_t& t : snap_ticks) t += start_tick;
  std::size_t next_snap = 0;
  std::vector<std::string> snap_files;
  bool snap_failed = false;
  auto take_snapshots = [&]() {
#ifdef KUDAKU_HAVE_RENDER
    const std::uint64_t tick = world.state().tick;
    while (next_snap < snap_ticks.size() && snap_ticks[next_snap] < tick) ++next_snap;
    if (next_snap >= snap_ticks.size() || snap_ticks[next_snap] != tick || snap_failed) return;
    ++next_snap;
    render::Frame frame = render::frame_from_world(world);
    frame.title = scene.name;
    for (const std::string& style : opt.snapshot_draw) {
      char name[64];
      std::snprintf(name, sizeof name, "_t%.3f%s.png", static_cast<double>(tick) * scene.dt_s,
                    style == "wire" ? "" : ("_" + style).c_str());
      const std::string path =
          (std::filesystem::path(opt.snapshot_dir) / (scene.name + name)).string();
      render::RenderOptions o = snap_opt;
      o.style = style == "solid" ? render::Style::kSolid
                : style == "both" ? render::Style::kBoth
                                  : render::Style::kWire;
      try {
        render::write_png(frame, o, path);
        snap_files.push_back(path);
      } catch (const std::exception& e) {
        std::cerr << "kudaku-sim: --snapshot: " << e.what() << '\n';
        snap_failed = true;
        break;
      }
    }
#else
    (void)next_snap;
#endif
  };
  if (snapshots) take_snapshots();
  std::vector<double> step_us;
  step_us.reserve(steps);

  std::signal(SIGINT, on_sigint);
  const bool show_progress = !opt.quiet && isatty(STDERR_FILENO);
  const auto wall_start = std::chrono::steady_clock::now();
  auto last_draw = wall_start;
  bool non_finite = false;
  double cg_sum = 0;
  int cg_max = 0;
  std::uint64_t contacts = 0, overflow = 0, list_builds = 0, list_spread = 0;
  core::StepProfile phase_sum;
  // --sample-every: the time series.
  const std::uint64_t sample_every =
      opt.sample_every_s > 0.0
          ? std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(opt.sample_every_s / scene.dt_s)))
          : 0;
  nlohmann::json samples = nlohmann::json::array();
  auto take_sample = [&] {
    nlohmann::json bodies = nlohmann::json::array();
    for (core::Index b = 0; b < world.model().bodies.size(); ++b) {
      const core::BodyStats st = world.body_stats(b);
      bodies.push_back({{"center_of_mass_m", {st.center_of_mass_m.x(), st.center_of_mass_m.y(),
                                              st.center_of_mass_m.z()}},
                        {"broken_fraction", st.broken_fraction},
                        {"yielded_fraction", st.yielded_fraction},
                        {"largest_fragment_share", st.largest_fragment_share}});
    }
    samples.push_back({{"t_s", static_cast<double>(world.state().tick) * scene.dt_s},
                       {"kinetic_j", world.kinetic_energy_j()},
                       {"elastic_j", world.elastic_energy_j()},
                       {"bodies", bodies}});
  };
  if (sample_every) take_sample();
  for (std::uint64_t k = 0; k < steps && !g_interrupted.load(); ++k) {
    for (; next_command < command_log.entries.size() &&
           command_log.entries[next_command].tick <= start_tick + k;
         ++next_command) {
      const CommandLog::Entry& e = command_log.entries[next_command];
      world.set_tool_target(e.tool, core::Vec3(e.p[0], e.p[1], e.p[2]),
                            core::Quat(e.q[0], e.q[1], e.q[2], e.q[3]));
    }
    world.step();
    const core::StepProfile& p = world.profile();
    step_us.push_back(p.total_us);
    cg_sum += p.cg_iterations;
    cg_max = std::max(cg_max, p.cg_iterations);
    contacts += p.contacts;
    phase_sum.forces_us += p.forces_us;
    phase_sum.solve_us += p.solve_us;
    phase_sum.integrate_us += p.integrate_us;
    phase_sum.contact_us += p.contact_us;
    phase_sum.plasticity_us += p.plasticity_us;
    phase_sum.fragments_us += p.fragments_us;
    overflow += p.contact_overflow;
    list_builds += p.contact_list_builds;
    list_spread += p.contact_list_spread;
    if (sample_every && world.state().tick % sample_every == 0) take_sample();
    if (snapshots) take_snapshots();
    if (!world.all_finite()) {
      non_finite = true;
      break;
    }
    if (show_progress) {
      const auto now = std::chrono::steady_clock::now();
      if (now - last_draw > std::chrono::milliseconds(100)) {
        print_progress(scene.name, static_cast<double>(k + 1) * scene.dt_s, duration, p.total_us,
                       false);  // simulated seconds of this run
        last_draw = now;
      }
    }
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  const std::uint64_t done = world.state().tick - start_tick;  // steps of this run
  if (show_progress) print_progress(scene.name, done * scene.dt_s, duration, 0.0, true);

  const Percentiles pct = percentiles(step_us);
  const std::string hash = hash_hex(state_hash(world.state()));

  auto vec = [](const core::Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); };
  nlohmann::json j;
  j["scene"] = scene.name;
  j["steps"] = done;
  j["threads"] = opt.threads;
  j["dt_s"] = scene.dt_s;
  j["sim_time_s"] = done * scene.dt_s;
  j["wall_time_s"] = wall_s;
  j["step_us"] = {{"p50", pct.p50}, {"p99", pct.p99}, {"max", pct.max}, {"mean", pct.mean}};
  const double nd = done ? static_cast<double>(done) : 1.0;
  j["phase_mean_us"] = {{"forces", phase_sum.forces_us / nd},
                        {"solve", phase_sum.solve_us / nd},
                        {"integrate", phase_sum.integrate_us / nd},
                        {"contact", phase_sum.contact_us / nd},
                        {"plasticity", phase_sum.plasticity_us / nd},
                        {"fragments", phase_sum.fragments_us / nd}};
  const core::Model& model = world.model();
  j["integrator"] = std::string(core::integrator_name(model.integrator));
  j["substeps"] = model.substeps;
  j["stability"] = {{"omega_max_rad_per_s", model.stability.omega_max_rad_per_s},
                    {"damping_max_per_s", model.stability.damping_max_per_s},
                    {"substep_limit_s", model.stability.substep_limit_s},
                    {"substeps_stable", model.stability.substeps_stable},
                    {"substep_max_s", model.stability.substep_max_s},
                    {"substeps_required", model.stability.substeps_required},
                    {"safety", scene.solver.substep_safety}};
  j["cg_iterations"] = {{"mean", done ? cg_sum / done : 0.0}, {"max", cg_max}};
  j["contact_list_builds"] = list_builds;
  j["contact_list_spread"] = list_spread;
  j["contacts"] = contacts;
  j["contact_overflow"] = overflow;
  j["state_hash"] = hash;
  j["start_tick"] = start_tick;
  if (snapshot)
    j["from_snapshot"] = {{"file", snapshot->file},
                          {"log_time", snapshot->log_time},
                          {"tick", snapshot->data.tick},
                          {"generation", snapshot->data.generation},
                          {"state_hash", hash_hex(snapshot->data.state_hash)}};
  j["finite"] = !non_finite;
  j["interrupted"] = g_interrupted.load();
  if (snapshots) j["snapshots"] = snap_files;
  if (sample_every) j["samples"] = samples;
  if (!scene.meshes.empty()) {
    j["meshes"] = nlohmann::json::array();
    for (const core::MeshSourceDesc& m : scene.meshes)
      j["meshes"].push_back({{"key", m.key},
                             {"file", m.path},
                             {"hash", m.hash},
                             {"triangles", m.triangles},
                             {"notes", m.notes}});
  }
  j["bodies"] = nlohmann::json::array();
  for (core::Index b = 0; b < world.model().bodies.size(); ++b) {
    const core::BodyStats st = world.body_stats(b);
    j["bodies"].push_back({{"name", world.model().body_names[b]},
                           {"masses", st.masses},
                           {"springs", st.springs},
                           {"broken_fraction", st.broken_fraction},
                           {"yielded_fraction", st.yielded_fraction},
                           {"fragments", st.fragments},
                           {"debris", st.debris},
                           {"largest_fragment_share", st.largest_fragment_share},
                           {"shape_change", st.shape_change},
                           {"shape_change_m", st.shape_change_m},
                           {"class", std::string(core::outcome_name(st.outcome))},
                           {"center_of_mass_m", vec(st.center_of_mass_m)},
                           {"velocity_m_per_s", vec(st.velocity_m_per_s)},
                           {"bounds_min_m", vec(st.bounds_min_m)},
                           {"bounds_max_m", vec(st.bounds_max_m)}});
  }

  if (!opt.quiet) {
    std::FILE* out = opt.json_path == "-" ? stderr : stdout;
    std::fprintf(out, "%s: %llu steps of %.3g ms (%.3f s simulated) in %.2f s wall%s\n",
                 scene.name.c_str(), static_cast<unsigned long long>(done), scene.dt_s * 1e3,
                 done * scene.dt_s, wall_s, g_interrupted.load() ? " (interrupted)" : "");
    if (model.integrator == core::Integrator::kSymplectic) {
      std::fprintf(out,
                   "  symplectic Euler, %d substeps per step (stability limit %d, bound at safety %g: %d)\n",
                   model.substeps, model.stability.substeps_stable, scene.solver.substep_safety,
                   model.stability.substeps_required);
      std::fprintf(out, "  step time: p50 %.1f us, p99 %.1f us, max %.1f us\n", pct.p50, pct.p99,
                   pct.max);
    } else {
      std::fprintf(out, "  implicit Euler; step time: p50 %.1f us, p99 %.1f us, max %.1f us; CG %.1f iterations/step\n",
                   pct.p50, pct.p99, pct.max, done ? cg_sum / done : 0.0);
    }
    std::fprintf(out,
                 "  phases (mean): forces %.1f, solve %.1f, integrate %.1f, contact %.1f, "
                 "plasticity %.1f, fragments %.1f us\n",
                 phase_sum.forces_us / nd, phase_sum.solve_us / nd, phase_sum.integrate_us / nd,
                 phase_sum.contact_us / nd, phase_sum.plasticity_us / nd,
                 phase_sum.fragments_us / nd);
    std::fprintf(out, "  %-12s %7s %7s %8s %8s %9s %8s  %s\n", "body", "masses", "springs",
                 "yielded", "broken", "fragments", "largest", "class");
    for (const auto& b : j["bodies"]) {
      std::fprintf(out, "  %-12s %7d %7d %7.1f%% %7.1f%% %9d %7.1f%%  %s\n",
                   b["name"].get<std::string>().c_str(), b["masses"].get<int>(),
                   b["springs"].get<int>(), 100.0 * b["yielded_fraction"].get<double>(),
                   100.0 * b["broken_fraction"].get<double>(), b["fragments"].get<int>(),
                   100.0 * b["largest_fragment_share"].get<double>(),
                   b["class"].get<std::string>().c_str());
    }
    for (const core::MeshSourceDesc& m : scene.meshes)
      std::fprintf(out, "  mesh %s: %s, %zu triangles, hash %s%s%s\n", m.key.c_str(), m.path.c_str(),
                   m.triangles, m.hash.c_str(), m.notes.empty() ? "" : "; ", m.notes.c_str());
    std::fprintf(out, "  state hash %s\n", hash.c_str());
    for (const std::string& f : snap_files) std::fprintf(out, "  snapshot %s\n", f.c_str());
  }
  if (!opt.json_path.empty()) {
    if (opt.json_path == "-") {
      std::cout << j.dump(2) << '\n';
    } else {
      json_file << j.dump(2) << '\n';
      json_file.flush();
      if (!json_file) {
        std::cerr << "kudaku-sim: cannot write " << opt.json_path << '\n';
        return 1;
      }
    }
  }
  if (non_finite) {
    std::cerr << "kudaku-sim: the state became non-finite at step " << done
              << " (a NaN or Inf position or velocity); the summary shows the state then\n";
    return 3;
  }
  if (snap_failed) return 1;
  return g_interrupted.load() ? 130 : 0;
}
