// kudaku-trace: steps a scene offline with core::World and records, per step, the simulated time,
// the step time (total and per phase, from core::StepProfile), the contact candidates and pairs
// and the CG iterations; writes them as CSV and plots step time and contact candidates over
// simulated time (the analog of Figs. 8-9 of Honma & Wakamatsu, which plot the loop time and the
// number of contact checks over time for patterns (a) and (d)).
//
//   kudaku-trace config/scenes/pattern_d.yaml --runs 5 --csv trace_d.csv
//       --png docs/images/trace_pattern_d.png --hist docs/images/trace_pattern_d_hist.png
//
// The scene is run --runs times from the start; the physics is deterministic, so every run gives
// the same counters (checked), and the time columns are the per-step median over the runs, which
// removes most of the scheduler's noise on a shared machine while keeping each step's own cost.
// A one-line Markdown summary goes to stdout, and with a tool in contact a line of the tool's
// surface contact: its time a step and per pressed triangle and substep, and its broad phase.
// A scene's tool holds its pose unless --tool-move moves its target (from the scene's pose, at
// --tool-speed, then held), e.g. into the block of the demo scene:
//
//   kudaku-trace config/scenes/demo.yaml --duration 2 --tool-move 0 0 -0.008
#include <CLI/CLI.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "chart/chart.hpp"
#include "config/scene_loader.hpp"
#include "core/world.hpp"

using namespace kudaku;

namespace {

// Time columns of one step, in the order of kTimeNames.
constexpr std::size_t kTimes = 8;
constexpr std::array<const char*, kTimes> kTimeNames = {
    "total_us", "forces_us", "solve_us", "integrate_us", "contact_us", "plasticity_us",
    "fragments_us", "tool_contact_us"};

struct StepRecord {
  std::uint64_t tick = 0;
  double time_s = 0;
  std::array<double, kTimes> us{};
  int cg_iterations = 0;
  double cg_relative_residual = 0;
  core::Index candidates = 0, pairs = 0, contacts = 0, floor_contacts = 0, broken = 0,
              yielded = 0, overflow = 0, builds = 0, spread = 0, tool_pressed = 0, tool_candidates = 0,
              tool_gathers = 0;

  bool same_counters(const StepRecord& o) const {
    return tick == o.tick && cg_iterations == o.cg_iterations && candidates == o.candidates &&
           pairs == o.pairs && contacts == o.contacts && floor_contacts == o.floor_contacts &&
           broken == o.broken && yielded == o.yielded && overflow == o.overflow && builds == o.builds &&
           spread == o.spread && tool_pressed == o.tool_pressed && tool_candidates == o.tool_candidates &&
           tool_gathers == o.tool_gathers;
  }
};

// Where tool 0's target goes: from the scene's pose by `offset`, at `speed`, then held.
struct ToolMove {
  core::Vec3 offset = core::Vec3::Zero();
  double speed_m_per_s = 0.01;
};

std::vector<StepRecord> run_once(const core::SceneDesc& scene, std::uint64_t steps, const ToolMove& move) {
  core::World world(scene);
  std::vector<StepRecord> out;
  out.reserve(steps);
  const bool moved = !world.model().tools.empty() && move.offset.norm() > 0.0;
  const core::Vec3 start = moved ? world.state().tool_target_position_m[0] : core::Vec3::Zero();
  const core::Quat turn = moved ? world.state().tool_target_orientation[0] : core::Quat::Identity();
  for (std::uint64_t s = 0; s < steps; ++s) {
    if (moved) {
      const double along = std::min(1.0, move.speed_m_per_s * double(s + 1) * scene.dt_s / move.offset.norm());
      world.set_tool_target(0, start + along * move.offset, turn);
    }
    world.step();
    const core::StepProfile& p = world.profile();
    StepRecord r;
    r.tick = world.state().tick;
    r.time_s = double(r.tick) * scene.dt_s;
    r.us = {p.total_us, p.forces_us, p.solve_us, p.integrate_us, p.contact_us, p.plasticity_us,
            p.fragments_us, p.tool_contact_us};
    r.cg_iterations = p.cg_iterations;
    r.cg_relative_residual = p.cg_relative_residual;
    r.candidates = p.contact_candidates;
    r.pairs = p.contact_pairs;
    r.contacts = p.contacts;
    r.floor_contacts = p.floor_contacts;
    r.broken = p.springs_broken;
    r.yielded = p.springs_yielded;
    r.overflow = p.contact_overflow;
    r.builds = p.contact_list_builds;
    r.spread = p.contact_list_spread;
    r.tool_pressed = p.tool_surface_contacts;
    r.tool_candidates = p.tool_contact_candidates;
    r.tool_gathers = p.tool_contact_gathers;
    out.push_back(r);
  }
  if (!world.all_finite()) std::fprintf(stderr, "kudaku-trace: the state is not finite at the end\n");
  return out;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Trailing mean over the last `window` values (fewer at the start).
std::vector<double> moving_mean(const std::vector<double>& v, std::size_t window) {
  std::vector<double> out(v.size());
  double sum = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    sum += v[i];
    if (i >= window) sum -= v[i - window];
    out[i] = sum / double(std::min(i + 1, window));
  }
  return out;
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / double(v.size());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kudaku-trace: per-step step time, contact candidates and CG iterations of a scene"};
  std::string scene_path, csv_path, png_path, hist_path, title;
  std::vector<std::string> overrides;
  double duration = -1;
  int runs = 5;
  std::size_t window = 10;
  app.add_option("scene", scene_path, "scene file (YAML)")->required();
  app.add_option("--set", overrides, "override a scene field, KEY=VALUE (as kudaku-sim)");
  app.add_option("--duration", duration, "simulated seconds (default: the scene's duration)");
  app.add_option("--runs", runs, "runs of the scene; time columns are per-step medians")
      ->check(CLI::Range(1, 1000));
  app.add_option("--average", window, "steps in the plot's moving mean of the times")
      ->check(CLI::Range(1, 100000));
  app.add_option("--csv", csv_path, "CSV file to write, one row per step");
  app.add_option("--png", png_path, "PNG plot: step time and contact candidates over time");
  app.add_option("--hist", hist_path, "PNG histogram of the step time with p50 / p99");
  app.add_option("--title", title, "plot title (default: the scene's name)");
  ToolMove move;
  std::vector<double> offset;
  app.add_option("--tool-move", offset, "move tool 0's target by DX DY DZ [m] from its pose in the scene")
      ->expected(3);
  app.add_option("--tool-speed", move.speed_m_per_s, "speed of --tool-move [m/s]")
      ->check(CLI::Range(1e-6, 10.0))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  core::SceneDesc scene;
  try {
    scene = config::load_scene_file(scene_path, overrides);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kudaku-trace: %s\n", e.what());
    return 2;
  }
  if (offset.size() == 3) {
    for (const double v : offset) {
      if (!std::isfinite(v) || std::abs(v) > 10.0) {
        std::fprintf(stderr, "kudaku-trace: --tool-move: %g is not a distance in [-10, 10] m\n", v);
        return 2;
      }
    }
    move.offset = core::Vec3(offset[0], offset[1], offset[2]);
    bool tool = false;
    for (const core::BodyDesc& b : scene.bodies) tool = tool || b.tool.enabled;
    if (!tool) {
      std::fprintf(stderr, "kudaku-trace: --tool-move: %s has no tool (no body with a tool: section)\n",
                   scene_path.c_str());
      return 2;
    }
  }
  if (duration < 0) duration = scene.duration_s;
  const auto steps = static_cast<std::uint64_t>(std::llround(duration / scene.dt_s));
  if (title.empty()) title = scene.name;

  // A first, unrecorded run warms caches and the allocator, as the server's first ticks would.
  run_once(scene, std::min<std::uint64_t>(steps, 50), move);
  std::vector<std::vector<StepRecord>> all;
  for (int k = 0; k < runs; ++k) all.push_back(run_once(scene, steps, move));
  std::vector<StepRecord> rec = all.front();
  for (std::size_t i = 0; i < rec.size(); ++i) {
    for (int k = 1; k < runs; ++k) {
      if (!all[k][i].same_counters(rec[i])) {
        std::fprintf(stderr, "kudaku-trace: run %d differs from run 0 at step %zu: not deterministic\n",
                     k, i);
        return 3;
      }
    }
    for (std::size_t c = 0; c < kTimes; ++c) {
      std::vector<double> v;
      for (int k = 0; k < runs; ++k) v.push_back(all[k][i].us[c]);
      rec[i].us[c] = median(v);
    }
  }

  std::vector<double> t, total, forces, solve, contact, rest, cand, pairs, cg;
  for (const StepRecord& r : rec) {
    t.push_back(r.time_s);
    total.push_back(r.us[0]);
    forces.push_back(r.us[1]);
    solve.push_back(r.us[2]);
    contact.push_back(r.us[4]);
    rest.push_back(r.us[3] + r.us[5] + r.us[6]);
    cand.push_back(double(r.candidates));
    pairs.push_back(double(r.pairs));
    cg.push_back(r.cg_iterations);
  }

  if (!csv_path.empty()) {
    std::FILE* f = std::fopen(csv_path.c_str(), "w");
    if (!f) {
      std::fprintf(stderr, "kudaku-trace: cannot write %s\n", csv_path.c_str());
      return 2;
    }
    std::fprintf(f, "tick,time_s");
    for (const char* n : kTimeNames) std::fprintf(f, ",%s", n);
    std::fprintf(f, ",cg_iterations,cg_relative_residual,contact_candidates,contact_pairs,contacts,"
                    "floor_contacts,springs_yielded,springs_broken,contact_overflow,contact_list_builds,"
                    "contact_list_spread,tool_surface_contacts,tool_contact_candidates,tool_contact_gathers\n");
    for (const StepRecord& r : rec) {
      std::fprintf(f, "%llu,%.6f", static_cast<unsigned long long>(r.tick), r.time_s);
      for (double v : r.us) std::fprintf(f, ",%.3f", v);
      std::fprintf(f, ",%d,%.3e,%u,%u,%u,%u,%u,%u,%u,%u,%u,%u,%u,%u\n", r.cg_iterations,
                   r.cg_relative_residual, unsigned(r.candidates), unsigned(r.pairs), unsigned(r.contacts),
                   unsigned(r.floor_contacts), unsigned(r.yielded), unsigned(r.broken),
                   unsigned(r.overflow), unsigned(r.builds), unsigned(r.spread), unsigned(r.tool_pressed),
                   unsigned(r.tool_candidates), unsigned(r.tool_gathers));
    }
    std::fclose(f);
  }

  const double p50 = chart::percentile(total, 50), p99 = chart::percentile(total, 99);
  const double pmax = chart::percentile(total, 100);
  const core::World probe(scene);
  const auto masses = probe.model().mass_count();

  try {
    if (!png_path.empty()) {
      using namespace chart;
      LineChart c;
      char buf[256];
      std::snprintf(buf, sizeof buf,
                    "%s: %u masses, step time (median of %d runs) and contact candidates",
                    title.c_str(), unsigned(masses), runs);
      c.title = buf;
      c.x.label = "simulated time [s]";
      c.x.min = 0.0;
      c.x.max = duration;
      std::snprintf(buf, sizeof buf, "step time [us]");
      c.panels = {Panel{.y = {.label = buf, .min = 0.0}, .legend = Legend::kAbove,
                        .height_weight = 1.3},
                  Panel{.y = {.label = "masses / pairs", .min = 0.0},
                        .y2 = {.label = "CG iterations", .min = 0.0},
                        .legend = Legend::kAbove}};
      const Color grey{0.72, 0.72, 0.72};
      c.series.push_back({.name = "total, each step", .x = t, .y = total, .color = grey,
                          .line_width_px = 1.0});
      std::snprintf(buf, sizeof buf, "total, mean of %zu steps", window);
      c.series.push_back({.name = buf, .x = t, .y = moving_mean(total, window),
                          .color = palette(0), .line_width_px = 2.2});
      c.series.push_back({.name = "solve", .x = t, .y = moving_mean(solve, window),
                          .color = palette(1), .line_width_px = 1.6});
      c.series.push_back({.name = "contact", .x = t, .y = moving_mean(contact, window),
                          .color = palette(2), .line_width_px = 1.6});
      c.series.push_back({.name = "forces", .x = t, .y = moving_mean(forces, window),
                          .color = palette(4), .line_width_px = 1.6});
      c.series.push_back({.name = "integrate + plasticity + fragments", .x = t,
                          .y = moving_mean(rest, window), .color = palette(5),
                          .line_width_px = 1.3, .dashed = true});
      c.series.push_back({.name = "contact candidates (surface masses checked)", .x = t,
                          .y = cand, .panel = 1, .style = Style::kStep, .color = palette(3),
                          .line_width_px = 1.8});
      c.series.push_back({.name = "contact pairs (closer than d_c)", .x = t, .y = pairs,
                          .panel = 1, .style = Style::kStep, .color = palette(9),
                          .line_width_px = 1.4});
      c.series.push_back({.name = "CG iterations (right axis)", .x = t, .y = cg, .panel = 1,
                          .right_axis = true, .style = Style::kStep, .color = palette(7),
                          .line_width_px = 1.0, .dashed = true});
      c.height_px = 560;
      write_png(c, png_path);
    }
    if (!hist_path.empty()) {
      chart::Histogram h = chart::histogram_from_samples(total, 10.0);
      h.title = title + ": step time per step (median of " + std::to_string(runs) + " runs)";
      h.x.label = "step time [us]";
      h.y.label = "steps";
      h.y.log = true;
      char a[64], b[64];
      std::snprintf(a, sizeof a, "p50 %.0f us", p50);
      std::snprintf(b, sizeof b, "p99 %.0f us", p99);
      h.markers = {{.x = p50, .label = a}, {.x = p99, .label = b}};
      chart::write_png(h, hist_path);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kudaku-trace: %s\n", e.what());
    return 2;
  }

  double cand_max = 0;
  for (double v : cand) cand_max = std::max(cand_max, v);
  std::printf("| scene | masses | steps | runs | p50 [us] | p99 [us] | max [us] | mean phases: forces / "
              "solve / contact / rest [us] | contact candidates: mean / max | pairs: mean | CG "
              "iterations: mean |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::printf("| %s | %u | %llu | %d | %.0f | %.0f | %.0f | %.0f / %.0f / %.0f / %.0f | %.0f / %.0f "
              "| %.1f | %.1f |\n",
              scene.name.c_str(), unsigned(masses), static_cast<unsigned long long>(steps), runs,
              p50, p99, pmax, mean(forces), mean(solve), mean(contact), mean(rest), mean(cand),
              cand_max, mean(pairs), mean(cg));
  // The ticks that rebuilt the contact list against the others (the p99 of a scene whose list is
  // rebuilt in more than 1 % of the ticks is set by those ticks).
  std::vector<double> with_total, with_contact, without_total, without_contact;
  for (const StepRecord& r : rec) {
    (r.builds > 0 ? with_total : without_total).push_back(r.us[0]);
    (r.builds > 0 ? with_contact : without_contact).push_back(r.us[4]);
  }
  auto p = [](const std::vector<double>& v, double q) { return v.empty() ? 0.0 : chart::percentile(v, q); };
  // The tool's surface contact over the steps it pressed in: its time a step, per pressed
  // triangle and substep, and its broad phase's triangles a substep and gathers a step.
  {
    std::vector<double> tool_us;
    double pressed = 0, candidates = 0, gathers = 0, us_sum = 0;
    for (const StepRecord& r : rec) {
      if (r.tool_pressed == 0) continue;
      tool_us.push_back(r.us[7]);
      us_sum += r.us[7];
      pressed += double(r.tool_pressed);
      candidates += double(r.tool_candidates);
      gathers += double(r.tool_gathers);
    }
    if (!tool_us.empty()) {
      const double n = double(tool_us.size()), substeps = double(probe.model().substeps);
      std::printf("\n| steps with the tool pressing | tool contact p50 / p99 [us a step] | per pressed triangle "
                  "and substep [ns] | triangles pressed / looked at, a substep | surface triangles (all bodies) | "
                  "gathers a step |\n|---|---|---|---|---|---|\n");
      std::printf("| %zu | %.1f / %.1f | %.0f | %.1f / %.1f | %zu | %.3f |\n", tool_us.size(),
                  chart::percentile(tool_us, 50), chart::percentile(tool_us, 99), 1000.0 * us_sum / pressed,
                  pressed / (n * substeps), candidates / (n * substeps), probe.surface().size(), gathers / n);
    }
  }
  std::printf("\n| ticks | count | step p50 / p99 [us] | contact phase p50 [us] |\n|---|---|---|---|\n");
  std::printf("| that rebuilt the contact list | %zu | %.0f / %.0f | %.0f |\n", with_total.size(),
              p(with_total, 50), p(with_total, 99), p(with_contact, 50));
  std::printf("| the others | %zu | %.0f / %.0f | %.0f |\n", without_total.size(), p(without_total, 50),
              p(without_total, 99), p(without_contact, 50));
  return 0;
}
