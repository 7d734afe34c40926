// kudaku-snapshot: headless PNG snapshots of a running kudaku-server (docs/viewer.md,
// "Headless snapshots"). Subscribes to BodyTopology, BodyState and SimStatus; when the BodyState
// of every body for a chosen tick has arrived (same tick, same generation as the topology), it
// fills a kudaku_render Frame and writes DIR/snapshot_tick<TICK>.png. No display, no OpenGL.
#include "render/render.hpp"
#include "snapshot/collector.hpp"

#include "kudaku_client/clock.hpp"
#include "kudaku_client/dds_options.hpp"
#include "kudaku_client/signals.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>

namespace {

namespace kd = kudaku::dds;
namespace client = kudaku::client;
namespace render = kudaku::render;
using kudaku::snapshot::Collector;
using kudaku::snapshot::Snapshot;

constexpr int kExitOk = 0, kExitUsage = 1, kExitDds = 2, kExitMissed = 3, kExitWrite = 4;

struct Options {
  client::DdsOptions dds;
  std::string out_dir;
  std::string at_ticks, size = "800x600", view = "35,25";
  uint64_t every_ticks = 0, count = 0;
  double timeout_s = 30.0;
  double floor_height_m = 0.0;
  bool no_floor = false;
  std::string draw = "wire";
};

std::string join(const std::vector<uint64_t>& v) {
  std::string s;
  for (const uint64_t t : v) s += (s.empty() ? "" : ",") + std::to_string(t);
  return s;
}

render::Frame make_frame(const Snapshot& snap, double dt_s, const Options& opt) {
  render::Frame f;
  for (std::size_t bi = 0; bi < snap.bodies.size(); ++bi) {
    const kudaku::viewer::Body& b = snap.bodies[bi];
    const auto base = static_cast<render::Index>(f.position_m.size());
    for (uint32_t i = 0; i < b.mass_count; ++i) {
      f.position_m.emplace_back(b.position[3 * i + 0], b.position[3 * i + 1], b.position[3 * i + 2]);
      f.body_of_mass.push_back(static_cast<render::Index>(bi));
    }
    for (std::size_t s = 0; s < b.spring_a.size(); ++s) {
      f.spring_a.push_back(base + b.spring_a[s]);
      f.spring_b.push_back(base + b.spring_b[s]);
      // SPRING_ELASTIC/YIELDED/BROKEN are render::kElastic/kYielded/kBroken (0, 1, 2).
      const uint8_t st = b.spring_state[s];
      f.spring_state.push_back(st <= uint8_t{render::kBroken} ? st : uint8_t{render::kElastic});
    }
    if (bi < snap.surfaces.size())
      for (const client::SurfaceTri& t : snap.surfaces[bi]) {
        render::Triangle tri;
        for (int k = 0; k < 3; ++k) tri.mass[k] = base + t.mass[k];
        tri.crack = t.kind == kudaku_SURFACE_CRACK;
        f.triangles.push_back(tri);
      }
    f.body_is_tool.push_back(b.is_tool ? 1 : 0);
    f.body_name.push_back(b.name.empty() ? "body " + std::to_string(b.id) : b.name);
    f.body_class.push_back(kudaku::viewer::outcome_name(b.outcome));
  }
  f.floor_enabled = !opt.no_floor;
  f.floor_height_m = opt.floor_height_m;
  f.title = "kudaku-server, generation " + std::to_string(snap.generation);
  f.tick = snap.tick;
  f.time_s = static_cast<double>(snap.tick) * dt_s;
  return f;
}

int run(const Options& opt, Collector& collector, const render::RenderOptions& ropt) {
  std::error_code ec;
  std::filesystem::create_directories(opt.out_dir, ec);
  if (ec || !std::filesystem::is_directory(opt.out_dir)) {
    std::fprintf(stderr, "kudaku-snapshot: cannot create %s: %s\n", opt.out_dir.c_str(),
                 ec.message().c_str());
    return kExitWrite;
  }
  std::unique_ptr<client::DdsSession> session;
  try {
    session = client::open_dds(opt.dds);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kudaku-snapshot: DDS: %s\n", e.what());
    return kExitDds;
  }
  const kd::Participant& participant = *session->participant;
  // The preset QoS of each topic (docs/protocol.md): topology reliable + transient-local, so a
  // late subscriber gets every body; state and status best-effort keep-last-1.
  const kd::Topic<kudaku_BodyTopology> topology_topic(participant);
  const kd::Topic<kudaku_BodyState> state_topic(participant);
  const kd::Topic<kudaku_SimStatus> status_topic(participant);
  kd::Reader<kudaku_BodyTopology> topology_reader(topology_topic, 256);
  kd::Reader<kudaku_BodyState> state_reader(state_topic, 256);
  kd::Reader<kudaku_SimStatus> status_reader(status_topic, 4);
  // BodySurface: every sample in order (changes build on each other): a plain take with loans.
  const kd::Topic<kudaku_BodySurface> surface_topic(participant);
  const kd::Entity surface_reader(kd::check_entity(
      dds_create_reader(participant.handle(), surface_topic.handle(),
                        kd::preset_qos(kd::QosPreset::kSurface).get(), nullptr),
      "dds_create_reader", kudaku_TOPIC_BODY_SURFACE));
  kd::Sample<kudaku_SimStatus> status;
  bool have_status = false;
  std::fprintf(stderr, "kudaku-snapshot: domain %d, %s\n", opt.dds.domain_id,
               session->config_source.c_str());

  const auto timeout_ns = static_cast<int64_t>(opt.timeout_s * 1e9);
  int64_t deadline = client::monotonic_ns() + timeout_ns;
  bool was_matched = false, ever_matched = false;
  std::size_t reported_past = 0;
  while (!collector.done() && !client::stop_requested()) {
    state_reader.wait(50'000'000);  // 50 ms, so signals and the deadline are noticed
    bool matched = was_matched;
    try {
      matched = topology_reader.matched_writers() > 0;
    } catch (const std::exception&) {
    }
    if (matched && !was_matched) std::fprintf(stderr, "kudaku-snapshot: server found\n");
    if (was_matched && !matched) {
      std::fprintf(stderr, "kudaku-snapshot: error: the server went away at tick %llu before "
                           "ticks %s came\n",
                   static_cast<unsigned long long>(collector.last_tick()),
                   join(collector.pending_targets()).c_str());
      return kExitMissed;
    }
    was_matched = matched;
    ever_matched = ever_matched || matched;
    // Topologies first, so states that arrived with them are accepted.
    if (topology_reader.take_latest_per_key() > 0)
      for (const auto& t : topology_reader.latest()) collector.apply_topology(t);
    if (status_reader.take_latest(*status) == 1) have_status = true;
    for (;;) {
      constexpr int kBatch = 16;
      void* buf[kBatch] = {};
      dds_sample_info_t info[kBatch];
      const dds_return_t n = dds_take(surface_reader.get(), buf, info, kBatch, kBatch);
      if (n <= 0) break;
      for (dds_return_t i = 0; i < n; ++i)
        if (info[i].valid_data) collector.apply_surface(*static_cast<const kudaku_BodySurface*>(buf[i]));
      (void)dds_return_loan(surface_reader.get(), buf, n);
      if (n < kBatch) break;
    }
    if (state_reader.take_latest_per_key() > 0) {
      for (const auto& s : state_reader.latest()) {
        const std::optional<Snapshot> snap = collector.apply_state(s);
        for (; reported_past < collector.past().size(); ++reported_past)
          std::fprintf(stderr, "kudaku-snapshot: error: tick %llu already past (the server was "
                               "at tick %llu of generation %u when kudaku-snapshot joined)\n",
                       static_cast<unsigned long long>(collector.past()[reported_past]),
                       static_cast<unsigned long long>(collector.last_tick()),
                       collector.last_generation());
        if (!snap) continue;
        const double dt_s = have_status && status->tick > 0
                                ? static_cast<double>(status->sim_time_ns) * 1e-9 /
                                      static_cast<double>(status->tick)
                                : 1e-3;
        const std::string path = (std::filesystem::path(opt.out_dir) /
                                  ("snapshot_tick" + std::to_string(snap->tick) + ".png"))
                                     .string();
        try {
          render::write_png(make_frame(*snap, dt_s, opt), ropt, path);
        } catch (const std::exception& e) {
          std::fprintf(stderr, "kudaku-snapshot: cannot write %s: %s\n", path.c_str(), e.what());
          return kExitWrite;
        }
        std::printf("%s\n", path.c_str());
        std::fflush(stdout);
        deadline = client::monotonic_ns() + timeout_ns;
        if (collector.done()) break;
      }
    }
    if (client::monotonic_ns() > deadline) {
      if (!ever_matched)
        std::fprintf(stderr, "kudaku-snapshot: error: no server on domain %d within %g s\n",
                     opt.dds.domain_id, opt.timeout_s);
      else if (!collector.seen_state())
        std::fprintf(stderr, "kudaku-snapshot: error: server found but no BodyState within %g s "
                             "(is it paused or still loading?)\n", opt.timeout_s);
      else
        std::fprintf(stderr, "kudaku-snapshot: error: ticks %s did not come within %g s (the "
                             "server is at tick %llu of generation %u)\n",
                     join(collector.pending_targets()).c_str(), opt.timeout_s,
                     static_cast<unsigned long long>(collector.last_tick()),
                     collector.last_generation());
      return kExitMissed;
    }
  }
  if (!collector.past().empty()) return kExitMissed;
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "kudaku-snapshot: headless PNG snapshots of a running kudaku-server (docs/viewer.md,\n"
      "\"Headless snapshots\"). Writes DIR/snapshot_tick<TICK>.png for each chosen tick once the\n"
      "BodyState of every body for it has arrived, prints each path, and exits. Without\n"
      "--at-ticks or --every-ticks it draws the next complete tick.\n"
      "Exit codes: 0 done, 1 usage, 2 DDS error, 3 ticks missed (timeout, already past, server\n"
      "gone), 4 cannot write.",
      "kudaku-snapshot"};
  Options opt;
  client::add_dds_options(app, opt.dds);
  app.add_option("--out", opt.out_dir, "directory for the PNG files (created if missing)")
      ->required();
  auto* at = app.add_option("--at-ticks", opt.at_ticks,
                            "comma-separated ticks to draw; each at the first tick >= it with a "
                            "state of every body");
  auto* every = app.add_option("--every-ticks", opt.every_ticks,
                               "draw every multiple of N ticks (at the first complete tick >= it)")
                    ->check(CLI::PositiveNumber);
  at->excludes(every);
  app.add_option("--count", opt.count,
                 "stop after K files (default: all --at-ticks; unbounded with --every-ticks)")
      ->check(CLI::PositiveNumber);
  app.add_option("--size", opt.size, "image size WxH [px]")->capture_default_str();
  app.add_option("--view", opt.view, "camera azimuth,elevation [deg]")->capture_default_str();
  app.add_option("--timeout", opt.timeout_s,
                 "fail when no file was written for this long [s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--floor-height", opt.floor_height_m,
                 "height of the floor plane [m] (not in the protocol; the shipped scenes use 0)")
      ->capture_default_str();
  app.add_flag("--no-floor", opt.no_floor, "do not draw the floor");
  app.add_option("--draw", opt.draw,
                 "wire: springs and masses (default); solid: the bodies' surfaces "
                 "(kudaku/BodySurface) lit, crack faces amber, yielded material tinted; both")
      ->check(CLI::IsMember({"wire", "solid", "both"}))
      ->capture_default_str();
  kudaku::snapshot::Plan plan;
  render::RenderOptions ropt;
  try {
    app.parse(argc, argv);
    if (!opt.at_ticks.empty()) plan.at_ticks = kudaku::snapshot::parse_ticks(opt.at_ticks);
    std::tie(ropt.width, ropt.height) = kudaku::snapshot::parse_size(opt.size);
    std::tie(ropt.camera.azimuth_deg, ropt.camera.elevation_deg) =
        kudaku::snapshot::parse_view(opt.view);
    ropt.style = opt.draw == "solid"  ? render::Style::kSolid
                 : opt.draw == "both" ? render::Style::kBoth
                                      : render::Style::kWire;
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "kudaku-snapshot: %s\n", e.what());
    return kExitUsage;
  }
  plan.every_ticks = opt.every_ticks;
  plan.count = opt.count;
  client::install_stop_handlers();
  Collector collector(plan);
  try {
    return run(opt, collector, ropt);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kudaku-snapshot: %s\n", e.what());
    return kExitDds;
  }
}
