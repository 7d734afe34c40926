#include "haptic_study/study.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <sstream>
#include <stdexcept>

#include "chart/chart.hpp"

namespace kudaku::haptics_study {

LoopSetup make_setup(const RunOptions& o) {
  LoopSetup s;
  s.scene_path = o.scene;
  s.scene_overrides = o.overrides;
  const std::optional<haptics::DeviceProfile> p = haptics::builtin_profile(o.profile);
  if (!p) throw std::invalid_argument("unknown device profile '" + o.profile + "'");
  s.profile = *p;
  if (o.coupling_stiffness) s.profile.coupling_stiffness_n_per_m = *o.coupling_stiffness;
  if (o.coupling_damping) s.profile.coupling_damping_ns_per_m = *o.coupling_damping;
  s.device_mass_kg = hand::device_mass_kg(o.profile).value_or(0.045);
  if (o.grip != "open") {
    s.grip = hand::builtin_grip(o.grip);
    if (!s.grip) throw std::invalid_argument("unknown grip '" + o.grip + "'");
  }
  s.delay_ticks = o.delay_ticks;
  s.threads = o.threads;
  s.duration_s = o.duration_s;
  return s;
}

std::unique_ptr<tool::Motion> make_motion(const RunOptions& o) {
  if (o.motion == "poke") {
    tool::PokeParams p;
    p.start = o.start;
    p.target = o.target;
    p.depth = o.depth_m;
    p.speed = o.speed_m_per_s;
    p.dwell = o.hold_s;
    p.pause = 0.2;
    p.repeat = 1;
    return tool::make_poke(p);
  }
  if (o.motion == "press") {
    tool::PressParams p;
    p.start = o.start;
    p.target = o.target;
    p.depth = o.depth_m;
    p.speed = o.speed_m_per_s;
    p.hold = o.hold_s;
    return tool::make_press(p);
  }
  if (o.motion == "sweep") {
    tool::SweepParams p;
    p.from = o.start;
    p.to = o.target;
    p.speed = o.speed_m_per_s;
    p.cycles = o.cycles;
    return tool::make_sweep(p);
  }
  throw std::invalid_argument("unknown motion '" + o.motion + "'");
}

LoopResult run_once(const RunOptions& o) {
  const std::unique_ptr<tool::Motion> motion = make_motion(o);
  LoopResult r = run_closed_loop(make_setup(o), *motion);
  if (!o.csv.empty()) hand::write_csv(r.trace, o.csv);
  if (!o.plot_prefix.empty()) {
    const std::string title = o.motion + ", " + std::filesystem::path(o.scene).filename().string() + ", " +
                              o.profile + ", " + (o.grip == "open" ? std::string("position-commanded") : o.grip + " grip");
    hand::plot_time(r.trace, title, o.plot_prefix + "-time.png");
    hand::plot_force_depth(hand::first_contact_episode(r.trace), "force against depth: " + title,
                           o.plot_prefix + "-force-depth.png");
  }
  if (!o.plot_prefix.empty() && o.motion == "sweep") {
    const std::string title = "slide, " + std::filesystem::path(o.scene).filename().string() + ", " + o.profile +
                              ", " + (o.grip == "open" ? std::string("position-commanded") : o.grip + " grip");
    plot_slide(r.trace, title, o.plot_prefix + "-slide.png");
  }
  return r;
}

SlideFigures slide_figures(const hand::Trace& t) {
  SlideFigures f;
  // The level passes of the aim in contact: runs of ticks whose aim moves level (its z change
  // under 1 % of its travel) in one direction; each pass's second half counts (its first half holds
  // the turn: the stick spring and the coupling stretched the other way first).
  std::vector<std::size_t> pass;
  double sideways = 0, normal = 0;
  auto close_pass = [&] {
    for (std::size_t j = pass.size() / 2; j < pass.size(); ++j) {
      const std::size_t i = pass[j];
      const client::Vec3 v = t[i].reference_m - t[i - 1].reference_m;
      const double against = -client::dot(t[i].force_n, v) / client::norm(v);
      sideways += against;
      normal += t[i].force_n.z;
      f.ratio_min = std::min(f.ratio_min, against / t[i].force_n.z);
      f.ratio_max = std::max(f.ratio_max, against / t[i].force_n.z);
      ++f.ticks;
    }
    pass.clear();
  };
  client::Vec3 dir{};
  for (std::size_t i = 1; i < t.size(); ++i) {
    const client::Vec3 v = t[i].reference_m - t[i - 1].reference_m;
    const double sv = client::norm(v);
    const bool level = sv > 0 && std::abs(v.z) <= 0.01 * sv && t[i].contacts > 0 && t[i].force_n.z > 0;
    if (!level || (!pass.empty() && client::dot(v, dir) <= 0)) close_pass();
    if (!level) continue;
    if (pass.empty()) {
      ++f.passes;
      dir = v;
    }
    pass.push_back(i);
  }
  close_pass();
  // The energy delivered to the hand after the aim's first return to where it started: over whole
  // closed cycles, without the start's settling (the sweep starts pressed into the face).
  bool away = false;
  for (std::size_t i = 1; i < t.size(); ++i) {
    const double d = client::norm(t[i].reference_m - t[0].reference_m);
    if (d > 1e-4) away = true;
    if (away && d < 1e-7) {
      f.later_cycles = true;
      f.later_cycles_energy_j = t.back().energy_j - t[i].energy_j;
      f.later_cycles_max_energy_j = 0;
      for (std::size_t j = i; j < t.size(); ++j)
        f.later_cycles_max_energy_j = std::max(f.later_cycles_max_energy_j, t[j].energy_j - t[i].energy_j);
      break;
    }
  }
  if (f.ticks > 0) {
    f.mean_sideways_n = sideways / static_cast<double>(f.ticks);
    f.mean_normal_n = normal / static_cast<double>(f.ticks);
    f.ratio = sideways / normal;
  }
  return f;
}

void plot_slide(const hand::Trace& trace, const std::string& title, const std::string& path) {
  using namespace kudaku::chart;
  LineChart c;
  c.title = title;
  c.x.label = "time [s]";
  c.height_px = 700;
  c.panels = {Panel{.y = {.label = "x [mm]"}}, Panel{.y = {.label = "force [N]"}},
              Panel{.y = {.label = "sideways / normal"}, .height_weight = 0.7}};
  Series ref{.name = "reference (hand's aim)", .dashed = true}, pos{.name = "handle"};
  Series fx{.name = "F_x (sideways)", .panel = 1}, fz{.name = "F_z (normal)", .panel = 1};
  Series ratio{.name = "-F_x / F_z", .panel = 2};
  for (const hand::TraceRow& r : trace) {
    ref.x.push_back(r.t_s);
    ref.y.push_back(r.reference_m.x * 1e3);
    pos.x.push_back(r.t_s);
    pos.y.push_back(r.position_m.x * 1e3);
    fx.x.push_back(r.t_s);
    fx.y.push_back(r.force_n.x);
    fz.x.push_back(r.t_s);
    fz.y.push_back(r.force_n.z);
    if (r.contacts > 0 && r.force_n.z > 0.05) {
      ratio.x.push_back(r.t_s);
      ratio.y.push_back(-r.force_n.x / r.force_n.z);
    }
  }
  c.series = {ref, pos, fx, fz, ratio};
  write_png(c, path);
}

std::string describe(const LoopResult& r) {
  const hand::TraceFigures& f = r.figures;
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "peak |F| %.3f N at %.3f s, %.2f mm below first contact; largest drop within 20 ms "
                "%.3f N (%.0f %% of the force at t %.3f s)\n"
                "energy delivered to the hand %.4f mJ (largest running value %.4f mJ); RMS |F| %.4f N; "
                "contact in %zu of %zu ticks\n"
                "springs %u: yielded %u, broken %u; fragments %u; tool springs yielded %u, broken %u; world finite %s; largest kinetic "
                "energy %.3g J\n"
                "substeps %d; step mean %.1f us, p50 %.1f us, p99 %.1f us, max %.1f us on %d thread(s) (this machine, not a benchmark)",
                f.peak_force_n, f.peak_t_s, f.peak_depth_m * 1e3, f.largest_drop_n,
                100 * f.largest_drop_share, f.largest_drop_t_s, f.energy_delivered_j * 1e3,
                f.max_energy_delivered_j * 1e3, f.rms_force_n, f.contact_ticks, r.trace.size(),
                r.springs, r.yielded, r.broken, r.fragments, r.tool_yielded, r.tool_broken, r.finite ? "yes" : "NO",
                r.body_kinetic_max_j, r.substeps, r.mean_step_us, r.p50_step_us, r.p99_step_us, r.max_step_us, r.step_threads);
  std::string out = buf;
  // The world's kinetic energy, mean per second of the run: energy pumped in shows as growth.
  out += "\nkinetic energy per second [uJ]:";
  for (std::size_t b = 0; b + 1000 <= r.kinetic_j.size(); b += 1000) {
    double sum = 0;
    for (std::size_t i = b; i < b + 1000; ++i) sum += r.kinetic_j[i];
    std::snprintf(buf, sizeof buf, " %.3g", sum / 1000 * 1e6);
    out += buf;
  }
  // A level slide in contact (a sweep): the friction's figures.
  const SlideFigures sf = slide_figures(r.trace);
  if (sf.ticks > 0) {
    std::snprintf(buf, sizeof buf,
                  "\nsliding (the second halves of %zu level passes in contact, %zu ticks): force against the "
                  "motion / normal force %.4f (mean %.4f N / %.4f N; per tick %.4f .. %.4f)",
                  sf.passes, sf.ticks, sf.ratio, sf.mean_sideways_n, sf.mean_normal_n, sf.ratio_min, sf.ratio_max);
    out += buf;
  }
  if (sf.ticks > 0 && sf.later_cycles) {
    std::snprintf(buf, sizeof buf,
                  "\nenergy delivered to the hand after the first cycle (closed cycles): %.4f mJ (largest running value %.4f mJ)",
                  sf.later_cycles_energy_j * 1e3, sf.later_cycles_max_energy_j * 1e3);
    out += buf;
  }
  return out;
}

double tail_peak_to_peak_n(const hand::Trace& trace, std::size_t window) {
  if (trace.empty()) return 0;
  const std::size_t b = trace.size() > window ? trace.size() - window : 0;
  double lo = 1e300, hi = -1e300;
  for (std::size_t i = b; i < trace.size(); ++i) {
    const double f = client::norm(trace[i].force_n);
    lo = std::min(lo, f);
    hi = std::max(hi, f);
  }
  return hi - lo;
}

namespace {

namespace fs = std::filesystem;

// The study's materials, as overrides of config/scenes/demo.yaml's block material "brittle"
// (the block stays clamped by its bottom layer, so it cannot slide away on the frictionless floor).
struct StudyMaterial {
  const char* name;
  const char* what;
  std::vector<std::string> overrides;
};

std::vector<StudyMaterial> study_materials() {
  auto mat = [](double mass, double k1, double k2, double gamma, double y, double b) {
    char buf[5][96];
    std::snprintf(buf[0], sizeof buf[0], "materials.brittle.mass=%g", mass);
    std::snprintf(buf[1], sizeof buf[1], "materials.brittle.k1=%g", k1);
    std::snprintf(buf[2], sizeof buf[2], "materials.brittle.k2=%g", k2);
    std::snprintf(buf[3], sizeof buf[3], "materials.brittle.gamma=%g", gamma);
    std::snprintf(buf[4], sizeof buf[4], "materials.brittle.yield_ratio=%g", y);
    std::vector<std::string> o(std::begin(buf), std::end(buf));
    char bb[96];
    std::snprintf(bb, sizeof bb, "materials.brittle.break_ratio=%g", b);
    o.insert(o.begin() + 4, bb);  // break before yield: the loader checks yield < break at the end
    return o;
  };
  return {
      {"paper", "the paper's: mass 0.1 g, k1 45 N/m, k2 0.45 N/m, gamma 0.01 N s/m, yield 1.05, break 1.10",
       mat(1e-4, 45, 0.45, 0.01, 1.05, 1.10)},
      {"rubber", "rubber-like: mass 1 g, k1 800 N/m, k2 80 N/m, gamma 0.1 N s/m, yield 1.3, break 1.6",
       mat(1e-3, 800, 80, 0.1, 1.3, 1.6)},
      {"brittle", "brittle (demo.yaml): mass 1 g, k1 800 N/m, k2 8 N/m, gamma 0.1 N s/m, yield 1.01, break 1.02",
       mat(1e-3, 800, 8, 0.1, 1.01, 1.02)},
  };
}

double tick_norm(const hand::TraceRow& r) { return client::norm(r.force_n); }

}  // namespace

double steady_rms_n(const hand::Trace& t, std::size_t* ticks) {
  double sum = 0;
  std::size_t n = 0, steady = 0;
  for (std::size_t i = 1; i < t.size(); ++i) {
    const client::Vec3 v = t[i].reference_m - t[i - 1].reference_m;
    const client::Vec3 w = i >= 2 ? t[i - 1].reference_m - t[i - 2].reference_m : client::Vec3{};
    const double dv = client::norm(v - w), sv = client::norm(v);
    steady = sv > 0 && dv <= 0.01 * sv ? steady + 1 : 0;
    if (steady >= 50) {
      sum += tick_norm(t[i]) * tick_norm(t[i]);
      ++n;
    }
  }
  if (ticks) *ticks = n;
  return n ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
}

namespace {

std::string fmt(const char* f, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, a);
  return buf;
}

}  // namespace

bool run_study(const RunOptions& base, const std::string& out_dir, std::ostream& log) {
  fs::create_directories(out_dir);
  std::ostringstream md;
  bool finite = true;
  const std::string demo = base.source_dir + "/config/scenes/demo.yaml";
  const std::string poke = base.source_dir + "/config/scenes/poke.yaml";
  const client::Vec3 top{0.0021, -0.0013, 0.062}, surface{0.0021, -0.0013, 0.059};
  auto note = [&](const LoopResult& r) { finite = finite && r.finite; };
  md << "# kudaku-haptics study\n\nEvery run: the server's tick in one process (scene loaded for the "
        "device profile, World::step, OutputShaper), the hand model of client_examples/hand, 1 ms "
        "ticks, the force rendered one tick after the pose it answers (--delay 1) unless noted.\n\n";

  // 1. Force against depth: a slow poke (5 mm/s, 15 mm past the contact height), open loop.
  md << "## Force against depth (slow poke, 5 mm/s, position-commanded)\n\n"
        "| material | profile | peak N | at depth mm | largest drop in 20 ms | broken springs | pieces | energy to hand mJ |\n"
        "|---|---|---|---|---|---|---|---|\n";
  for (const StudyMaterial& mat : study_materials()) {
    chart::LineChart c;
    c.title = std::string("force against depth: ") + mat.name + " block, slow poke";
    c.x.label = "depth below first contact [mm]";
    c.panels = {chart::Panel{.y = {.label = "|F| [N]"}, .legend = chart::Legend::kTopLeft}};
    for (const char* profile : {"touch", "falcon"}) {
      RunOptions o = base;
      o.scene = demo;
      o.overrides = mat.overrides;
      o.profile = profile;
      o.grip = "open";
      o.motion = "poke";
      o.start = top;
      o.target = surface;
      o.depth_m = 0.015;
      o.speed_m_per_s = 0.005;
      o.hold_s = 0.2;
      o.csv = out_dir + "/force-depth-" + mat.name + "-" + profile + ".csv";
      const LoopResult r = run_once(o);
      note(r);
      const hand::Trace ep = hand::first_contact_episode(r.trace);
      const std::vector<double> d = hand::depth_below_first_contact_m(ep);
      chart::Series sr{.name = profile};
      for (std::size_t i = 0; i < ep.size(); ++i) {
        if (i > 0 && d[i] < d[i - 1] - 1e-9) break;  // pressing in only
        sr.x.push_back(d[i] * 1e3);
        sr.y.push_back(tick_norm(ep[i]));
      }
      c.series.push_back(sr);
      const hand::TraceFigures& f = r.figures;
      md << "| " << mat.name << " | " << profile << " | " << fmt("%.3f", f.peak_force_n) << " | "
         << fmt("%.1f", f.peak_depth_m * 1e3) << " | " << fmt("%.0f %%", 100 * f.largest_drop_share)
         << " | " << r.broken << " of " << r.springs << " | " << r.fragments << " | "
         << fmt("%.3f", f.energy_delivered_j * 1e3) << " |\n";
    }
    chart::write_png(c, out_dir + "/force-depth-" + mat.name + ".png");
  }
  md << "\nMaterials (overrides of demo.yaml's block):\n";
  for (const StudyMaterial& mat : study_materials()) md << "- " << mat.name << ": " << mat.what << "\n";

  // 2. Free-space drag: a sweep 0.12 m above the floor (far from the block), 10 cm each way.
  md << "\n## Free-space drag (sweep 10 cm each way, z = 0.12 m)\n\n"
        "| profile | grip | speed m/s | RMS abs(F) steady N | max abs(F) N (turnarounds included) | steady ticks |\n"
        "|---|---|---|---|---|---|\n";
  {
    chart::LineChart c;
    c.title = "free-space drag: |F| during a sweep, Touch, open loop";
    c.x.label = "time [s]";
    c.panels = {chart::Panel{.y = {.label = "|F| [N]"}}};
    for (const char* profile : {"touch", "falcon"}) {
      for (const char* grip : {"open", "relaxed"}) {
        for (double v : {0.1, 0.3, 0.5}) {
          RunOptions o = base;
          o.scene = demo;
          o.profile = profile;
          o.grip = grip;
          o.motion = "sweep";
          o.start = {-0.05, 0.0, 0.12};
          o.target = {0.05, 0.0, 0.12};
          o.speed_m_per_s = v;
          const LoopResult r = run_once(o);
          note(r);
          std::size_t n = 0;
          const double rms = steady_rms_n(r.trace, &n);
          md << "| " << profile << " | " << grip << " | " << v << " | " << fmt("%.4f", rms) << " | "
             << fmt("%.3f", r.figures.peak_force_n) << " | " << n << " |\n";
          if (std::string(profile) == "touch" && std::string(grip) == "open") {
            chart::Series sr{.name = fmt("%.1f m/s", v)};
            for (const hand::TraceRow& row : r.trace) {
              sr.x.push_back(row.t_s);
              sr.y.push_back(tick_norm(row));
            }
            c.series.push_back(sr);
          }
        }
      }
    }
    chart::write_png(c, out_dir + "/drag.png");
  }

  // 3. Z-width: the coupling stiffnesses whose held contact does not oscillate, on a grid (the
  // outcome is not monotonic in the stiffness, so no bisection).
  const std::vector<double> grid = base.quick ? std::vector<double>{300, 1000, 3000, 10000}
                                              : std::vector<double>{300, 600, 1000, 1500, 2000, 3000, 5000,
                                                                    7000, 10000, 15000, 20000, 30000};
  md << "\n## Z-width: coupling stiffness against sustained oscillation\n\n"
        "Press 4 mm past the contact height into the rubber block at 1 cm/s, hold 3 s; the cell is "
        "the peak-to-peak of abs(F) over the last second of the hold [N], marked * when it is above "
        "0.02 N (sustained oscillation). The coupling damping is the profile's; the rendered "
        "stiffness is the held force over the handle's depth below the first contact.\n\n"
        "| profile | grip | delay | largest steady N/m (all below steady) | rendered stiffness there N/m |";
  for (double k : grid) md << " " << fmt("%.0f", k) << " |";
  md << "\n|---|---|---|---|---|";
  for (std::size_t g = 0; g < grid.size(); ++g) md << "---|";
  md << "\n";
  hand::Trace osc_trace, stable_trace;
  for (const char* profile : {"touch", "falcon"}) {
    for (const char* grip : {"relaxed", "stiff"}) {
      for (int delay : {1, 2}) {
        RunOptions o = base;
        o.scene = demo;
        o.overrides = study_materials()[1].overrides;
        o.profile = profile;
        o.grip = grip;
        o.delay_ticks = delay;
        o.motion = "press";
        o.start = top;
        o.target = surface;
        o.depth_m = 0.004;
        o.speed_m_per_s = 0.01;
        o.hold_s = 3.0;
        o.duration_s = 0.7 + 3.0;  // approach and hold; no retract
        std::string cells;
        double largest = 0, rendered = 0;
        bool all_steady = true;
        for (double k : grid) {
          o.coupling_stiffness = k;
          const LoopResult r = run_once(o);
          note(r);
          const double p2p = tail_peak_to_peak_n(r.trace, 1000);
          const bool steady = p2p <= 0.02 && r.finite;
          cells += " " + fmt("%.3f", p2p) + (steady ? "" : "*") + " |";
          if (steady && all_steady) {
            largest = k;
            const std::vector<double> d = hand::depth_below_first_contact_m(r.trace);
            rendered = d.back() > 0 ? tick_norm(r.trace.back()) / d.back() : 0.0;
          }
          all_steady = all_steady && steady;
          if (std::string(profile) == "touch" && std::string(grip) == "relaxed" && delay == 1) {
            if (k == 300) stable_trace = r.trace;
            if (!steady && osc_trace.empty()) {
              osc_trace = r.trace;
              hand::plot_time(osc_trace, fmt("Touch, relaxed grip, coupling %.0f N/m: oscillates", k),
                              out_dir + "/zwidth-oscillating.png");
            }
          }
        }
        md << "| " << profile << " | " << grip << " | " << delay << " | "
           << (largest > 0 ? fmt("%.0f", largest) : std::string("none")) << " | " << fmt("%.0f", rendered)
           << " |" << cells << "\n";
      }
    }
  }
  if (!stable_trace.empty())
    hand::plot_time(stable_trace, "Touch, relaxed grip, the shipped coupling (300 N/m): steady",
                    out_dir + "/zwidth-stable.png");

  // 4. Passivity: the energy the rendering delivers to the hand.
  md << "\n## Passivity: energy delivered to the hand (integral of F.v over the handle's motion)\n\n"
        "| run | grip | energy delivered mJ | largest running value mJ | peak N | world kinetic energy, 2nd s and last s of the hold uJ |\n"
        "|---|---|---|---|---|---|\n";
  const double press_s = base.quick ? 5.0 : 30.0;
  struct PressCase {
    const char* name;
    std::string scene;
    std::vector<std::string> overrides;
    client::Vec3 start, target;
    double depth;
  };
  const std::vector<PressCase> presses = {
      {"poke.yaml: paper block on the floor, 20 mm past contact", poke, {}, {0, 0, 0.07}, {0, 0, 0.059}, 0.020},
      {"demo.yaml, rubber block: 6 mm past contact", demo, study_materials()[1].overrides, {0, 0, 0.062}, {0, 0, 0.059}, 0.006},
  };
  for (const PressCase& pc : presses) {
    for (const char* grip : {"relaxed", "stiff", "open"}) {
      RunOptions o = base;
      o.scene = pc.scene;
      o.overrides = pc.overrides;
      o.grip = grip;
      o.motion = "press";
      o.start = pc.start;
      o.target = pc.target;
      o.depth_m = pc.depth;
      o.speed_m_per_s = 0.01;
      o.hold_s = press_s;
      const bool plot = std::string(grip) == "stiff" && &pc == &presses[0];
      if (plot) o.plot_prefix = out_dir + "/press";
      const LoopResult r = run_once(o);
      note(r);
      const double approach_s = (client::norm(pc.target - pc.start) + pc.depth) / 0.01;
      auto ke = [&](double t0) {
        const auto b = static_cast<std::size_t>(t0 * 1000);
        double sum = 0;
        std::size_t n = 0;
        for (std::size_t i = b; i < b + 1000 && i < r.kinetic_j.size(); ++i, ++n) sum += r.kinetic_j[i];
        return n ? sum / static_cast<double>(n) * 1e6 : 0.0;
      };
      md << "| " << pc.name << ", " << fmt("%.0f s", press_s) << " press | " << grip << " | "
         << fmt("%.4f", r.figures.energy_delivered_j * 1e3) << " | "
         << fmt("%.4f", r.figures.max_energy_delivered_j * 1e3) << " | " << fmt("%.3f", r.figures.peak_force_n)
         << " | " << fmt("%.3g", ke(approach_s + 1.0)) << " -> " << fmt("%.3g", ke(approach_s + press_s - 1.0)) << " |\n";
    }
  }
  for (const char* profile : {"touch", "falcon"}) {
    for (const char* grip : {"relaxed", "stiff"}) {
      RunOptions o = base;
      o.scene = demo;
      o.profile = profile;
      o.grip = grip;
      o.motion = "poke";
      o.start = top;
      o.target = surface;
      o.depth_m = 0.015;
      o.speed_m_per_s = 0.01;
      o.hold_s = 0.3;
      if (std::string(profile) == "touch" && std::string(grip) == "stiff") o.plot_prefix = out_dir + "/demo-poke";
      const LoopResult r = run_once(o);
      note(r);
      md << "| demo poke (" << profile << "), breaks: " << r.broken << " springs, " << r.fragments
         << " pieces; drop " << fmt("%.0f %% in 20 ms", 100 * r.figures.largest_drop_share) << " | " << grip << " | "
         << fmt("%.4f", r.figures.energy_delivered_j * 1e3) << " | "
         << fmt("%.4f", r.figures.max_energy_delivered_j * 1e3) << " | " << fmt("%.3f", r.figures.peak_force_n)
         << " | |\n";
    }
  }
  md << "\nEvery run's world stayed finite: " << (finite ? "yes" : "NO") << "\n";
  std::ofstream(out_dir + "/summary.md") << md.str();
  log << md.str();
  return finite;
}

}  // namespace kudaku::haptics_study
