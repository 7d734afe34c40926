// kudaku-map-image: runs the drop test (config/scenes/drop.yaml) in-process over a grid of
// (y_p, b_p - y_p) and draws the outcome class of each cell as a coloured map (PNG), with the
// broken percentage in each cell and the five class scenes of Fig. 6 marked.
//
//   kudaku-map-image --scene config/scenes/drop.yaml --gamma 0.01 --out docs/images/map.png
#include <CLI/CLI.hpp>
#include <cairo.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "config/scene_loader.hpp"
#include "core/world.hpp"

using namespace kudaku;

namespace {

std::vector<double> parse_list(const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) v.push_back(std::stod(item));
  return v;
}

struct Cell {
  core::Outcome outcome = core::Outcome::kStability;
  double broken = 0, yielded = 0;
};

struct Colour {
  double r, g, b;
};
Colour colour_of(core::Outcome o) {
  switch (o) {
    case core::Outcome::kStability: return {0.30, 0.62, 0.85};  // blue
    case core::Outcome::kCrack: return {0.98, 0.80, 0.30};      // yellow
    case core::Outcome::kCrush: return {0.60, 0.40, 0.80};      // purple
    case core::Outcome::kDisunion: return {0.95, 0.55, 0.20};   // orange
    case core::Outcome::kSmash: return {0.85, 0.20, 0.20};      // red
    case core::Outcome::kDent: return {0.62, 0.80, 0.62};       // pale green: not a paper class
  }
  return {0, 0, 0};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kudaku-map-image: drop-test outcome map over (y_p, b_p - y_p) as a PNG"};
  std::string scene = "config/scenes/drop.yaml", out = "map.png", material = "ball";
  std::string yps = "1.002,1.005,1.01,1.015,1.02,1.03,1.04,1.05,1.06,1.08,1.12,1.2";
  std::string gaps = "0.005,0.01,0.02,0.04,0.06,0.1,0.2,0.3,0.45,0.6";
  std::string marks =
      "1.2:1.3:stability,1.05:1.35:dent,1.04:1.08:crack,1.002:1.6:crush,1.01:1.05:disunion,1.01:1.02:smash";
  double gamma = 0.01, duration = 1.0;
  std::vector<std::string> overrides;
  unsigned threads = std::max(1u, std::thread::hardware_concurrency());
  app.add_option("--scene", scene, "drop-test scene file");
  app.add_option("--material", material, "material whose y_p, b_p, gamma are set");
  app.add_option("--gamma", gamma, "dashpot [N s/m]");
  app.add_option("--duration", duration, "simulated seconds per cell");
  app.add_option("--yield-ratios", yps, "y_p values (rows, bottom to top)");
  app.add_option("--gaps", gaps, "b_p - y_p values (columns, left to right)");
  app.add_option("--marks", marks, "points to mark, YP:BP:LABEL,...");
  app.add_option("--threads", threads, "worker threads");
  app.add_option("--set", overrides,
                 "override a scene value for every cell, e.g. --set solver.integrator=implicit (repeatable)");
  app.add_option("--out", out, "PNG file to write");
  CLI11_PARSE(app, argc, argv);

  const std::vector<double> ys = parse_list(yps), gs = parse_list(gaps);
  const std::size_t ny = ys.size(), ng = gs.size();
  std::vector<Cell> cells(ny * ng);
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  auto work = [&] {
    for (std::size_t k; (k = next++) < cells.size();) {
      const double yp = ys[k / ng], bp = yp + gs[k % ng];
      char buf[3][96];
      std::snprintf(buf[0], sizeof buf[0], "materials.%s.yield_ratio=%.6g", material.c_str(), yp);
      std::snprintf(buf[1], sizeof buf[1], "materials.%s.break_ratio=%.6g", material.c_str(), bp);
      std::snprintf(buf[2], sizeof buf[2], "materials.%s.gamma=%.6g", material.c_str(), gamma);
      try {
        std::vector<std::string> set = overrides;
        set.insert(set.end(), {buf[0], buf[1], buf[2]});
        const core::SceneDesc sd = config::load_scene_file(scene, set);
        core::World w(sd);
        const auto steps = static_cast<long>(std::llround(duration / sd.dt_s));
        for (long s = 0; s < steps; ++s) w.step();
        const core::BodyStats st = w.body_stats(0);
        cells[k] = {st.outcome, st.broken_fraction, st.yielded_fraction};
      } catch (const std::exception& e) {
        std::fprintf(stderr, "kudaku-map-image: %s\n", e.what());
        failed = true;
      } catch (...) {
        std::fprintf(stderr, "kudaku-map-image: cell %zu: unknown exception\n", k);
        failed = true;
      }
    }
  };
  {
    // Joined on every way out of this block: a thread that cannot be created (std::system_error)
    // leaves the ones already started to finish the cells, never a joinable std::thread behind.
    std::vector<std::thread> pool;
    struct JoinAll {
      std::vector<std::thread>& pool;
      ~JoinAll() {
        for (auto& t : pool)
          if (t.joinable()) t.join();
      }
    } join_all{pool};
    try {
      for (unsigned t = 0; t < threads; ++t) pool.emplace_back(work);
    } catch (const std::system_error& e) {
      std::fprintf(stderr, "kudaku-map-image: %zu of %u threads started (%s)\n", pool.size(), threads,
                   e.what());
      if (pool.empty()) work();  // this thread does the cells
    }
  }
  if (failed) return 2;

  // Layout.
  const double cw = 64, ch = 40, left = 70, top = 56, right = 170, bottom = 62;
  const int width = int(left + cw * double(ng) + right), height = int(top + ch * double(ny) + bottom);
  cairo_surface_t* surf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height);
  cairo_t* cr = cairo_create(surf);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  auto text = [&](double x, double y, const std::string& s, double size, double align = 0.0) {
    cairo_set_font_size(cr, size);
    cairo_text_extents_t e;
    cairo_text_extents(cr, s.c_str(), &e);
    cairo_move_to(cr, x - align * e.width, y);
    cairo_show_text(cr, s.c_str());
  };
  auto cell_x = [&](std::size_t j) { return left + cw * double(j); };
  auto cell_y = [&](std::size_t i) { return top + ch * double(ny - 1 - i); };  // y_p grows upward
  for (std::size_t i = 0; i < ny; ++i) {
    for (std::size_t j = 0; j < ng; ++j) {
      const Cell& c = cells[i * ng + j];
      const Colour col = colour_of(c.outcome);
      cairo_set_source_rgb(cr, col.r, col.g, col.b);
      cairo_rectangle(cr, cell_x(j), cell_y(i), cw, ch);
      cairo_fill(cr);
      cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
      char b[64];
      std::snprintf(b, sizeof b, "%.0f%% br", 100 * c.broken);
      text(cell_x(j) + cw / 2, cell_y(i) + ch / 2 - 2, b, 10, 0.5);
      std::snprintf(b, sizeof b, "%.0f%% yl", 100 * c.yielded);
      text(cell_x(j) + cw / 2, cell_y(i) + ch / 2 + 11, b, 10, 0.5);
    }
  }
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_set_line_width(cr, 1);
  for (std::size_t j = 0; j <= ng; ++j) {
    cairo_move_to(cr, cell_x(j), top);
    cairo_line_to(cr, cell_x(j), top + ch * double(ny));
  }
  for (std::size_t i = 0; i <= ny; ++i) {
    cairo_move_to(cr, left, top + ch * double(i));
    cairo_line_to(cr, left + cw * double(ng), top + ch * double(i));
  }
  cairo_stroke(cr);
  // Marks: the class scenes (nearest cell, a black ring with the label).
  std::stringstream ms(marks);
  for (std::string m; std::getline(ms, m, ',');) {
    const auto a = m.find(':'), b = m.find(':', a + 1);
    if (a == std::string::npos || b == std::string::npos) continue;
    const double yp = std::stod(m.substr(0, a)), bp = std::stod(m.substr(a + 1, b - a - 1));
    std::size_t bi = 0, bj = 0;
    for (std::size_t i = 0; i < ny; ++i) {
      if (std::abs(std::log(ys[i] - 1) - std::log(yp - 1)) < std::abs(std::log(ys[bi] - 1) - std::log(yp - 1))) bi = i;
    }
    for (std::size_t j = 0; j < ng; ++j) {
      if (std::abs(std::log(gs[j]) - std::log(bp - yp)) < std::abs(std::log(gs[bj]) - std::log(bp - yp))) bj = j;
    }
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_set_line_width(cr, 2.5);
    cairo_rectangle(cr, cell_x(bj) + 2, cell_y(bi) + 2, cw - 4, ch - 4);
    cairo_stroke(cr);
    text(cell_x(bj) + 4, cell_y(bi) + 10, m.substr(b + 1, 5), 9);
  }
  // Axes, title, legend.
  cairo_set_source_rgb(cr, 0, 0, 0);
  char title[160];
  std::snprintf(title, sizeof title, "drop test, gamma = %g N s/m, %g s: outcome class (broken %%, yielded %%)", gamma, duration);
  std::string subtitle = "boxed: the class scenes of Fig. 6 and the dent scene (nearest cell)";
  for (const std::string& o : overrides) subtitle += "; " + o;
  text(left, 24, title, 14);
  text(left, 42, subtitle, 11);
  for (std::size_t i = 0; i < ny; ++i) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", ys[i]);
    text(left - 6, cell_y(i) + ch / 2 + 4, b, 11, 1.0);
  }
  for (std::size_t j = 0; j < ng; ++j) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", gs[j]);
    text(cell_x(j) + cw / 2, top + ch * double(ny) + 16, b, 11, 0.5);
  }
  text(left + cw * double(ng) / 2, top + ch * double(ny) + 40, "b_p - y_p", 13, 0.5);
  cairo_save(cr);
  cairo_move_to(cr, 20, top + ch * double(ny) / 2 + 10);
  cairo_rotate(cr, -M_PI / 2);
  cairo_set_font_size(cr, 13);
  cairo_show_text(cr, "y_p");
  cairo_restore(cr);
  const core::Outcome all[] = {core::Outcome::kStability, core::Outcome::kDent, core::Outcome::kCrack,
                               core::Outcome::kCrush, core::Outcome::kDisunion, core::Outcome::kSmash};
  for (int k = 0; k < 6; ++k) {
    const double x = left + cw * double(ng) + 20, y = top + 10 + 28.0 * k;
    const Colour col = colour_of(all[k]);
    cairo_set_source_rgb(cr, col.r, col.g, col.b);
    cairo_rectangle(cr, x, y, 22, 18);
    cairo_fill(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    text(x + 30, y + 14, std::string(core::outcome_name(all[k])) + (all[k] == core::Outcome::kDent ? " *" : ""), 12);
  }
  cairo_set_source_rgb(cr, 0, 0, 0);
  text(left + cw * double(ng) + 20, top + 10 + 28.0 * 6 + 14, "* not one of the", 10);
  text(left + cw * double(ng) + 20, top + 10 + 28.0 * 6 + 27, "  paper's five", 10);
  cairo_destroy(cr);
  const cairo_status_t st = cairo_surface_write_to_png(surf, out.c_str());
  cairo_surface_destroy(surf);
  if (st != CAIRO_STATUS_SUCCESS) {
    std::fprintf(stderr, "kudaku-map-image: cannot write %s\n", out.c_str());
    return 1;
  }
  // The grid as text on stdout too (for the doc).
  for (std::size_t i = ny; i-- > 0;) {
    std::printf("%-6g", ys[i]);
    for (std::size_t j = 0; j < ng; ++j) std::printf(" %-9s", std::string(core::outcome_name(cells[i * ng + j].outcome)).c_str());
    std::printf("\n");
  }
  return 0;
}
