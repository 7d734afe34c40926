// kudaku_chart: see chart.hpp for the API and its rules.
#include "chart/chart.hpp"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <stdexcept>

namespace kudaku::chart {

namespace {

constexpr double kTitleSize = 17, kLabelSize = 14, kTickSize = 12.5, kLegendSize = 13;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using SurfacePtr = std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)>;
using ContextPtr = std::unique_ptr<cairo_t, decltype(&cairo_destroy)>;

struct Rect {
  double x = 0, y = 0, w = 0, h = 0;
};

// A resolved axis: its range (in log10 units for a log axis) and its tick values.
struct Scale {
  bool log = false;
  double lo = 0, hi = 1;          // data units, or log10 of them
  std::vector<double> major;      // in the same units as lo, hi
  std::vector<double> minor;      // log axes only: 2..9 of each decade
  double step = 1;                // linear tick step (for label precision)

  double to_unit(double v) const { return log ? std::log10(v) : v; }
  bool drawable(double v) const { return std::isfinite(v) && (!log || v > 0); }
  // Position in [0, 1] along the axis.
  double frac(double v) const { return (to_unit(v) - lo) / (hi - lo); }
};

double nice_step(double span, int target_ticks) {
  const double raw = span / std::max(1, target_ticks);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  const double nice = f <= 1.0 ? 1.0 : f <= 2.0 ? 2.0 : f <= 2.5 ? 2.5 : f <= 5.0 ? 5.0 : 10.0;
  return nice * mag;
}

// lo, hi: the data extent (or NaN when there is none); fixed ends override it.
Scale make_scale(const Axis& axis, double lo, double hi, int target_ticks) {
  Scale s;
  s.log = axis.log;
  const bool fixed_lo = axis.min.has_value(), fixed_hi = axis.max.has_value();
  if (fixed_lo) lo = *axis.min;
  if (fixed_hi) hi = *axis.max;
  if (axis.log) {
    if (!(lo > 0) || !std::isfinite(lo)) lo = (hi > 0 && std::isfinite(hi)) ? hi / 10 : 1;
    if (!(hi > 0) || !std::isfinite(hi)) hi = lo * 10;
    double l = std::log10(lo), h = std::log10(hi);
    if (!fixed_lo) l = std::floor(l + 1e-9);
    if (!fixed_hi) h = std::ceil(h - 1e-9);
    if (h - l < 1e-12) {
      if (!fixed_lo) l -= 1;
      if (!fixed_hi || h - l < 1e-12) h = l + 1;
    }
    s.lo = l;
    s.hi = h;
    const int d0 = static_cast<int>(std::floor(l)), d1 = static_cast<int>(std::ceil(h));
    const int decades = d1 - d0;
    const int every = decades > 12 ? (decades + 11) / 12 : 1;
    for (int d = d0; d <= d1; ++d) {
      if (d >= l - 1e-9 && d <= h + 1e-9 && (d - d0) % every == 0) s.major.push_back(d);
      for (int m = 2; m <= 9 && decades <= 12; ++m) {
        const double v = d + std::log10(double(m));
        if (v < l - 1e-9 || v > h + 1e-9) continue;
        // With at most two decades shown, 2 and 5 are labelled too.
        if (h - l <= 2.0 + 1e-9 && (m == 2 || m == 5)) s.major.push_back(v);
        else s.minor.push_back(v);
      }
    }
    std::sort(s.major.begin(), s.major.end());
    return s;
  }
  if (!std::isfinite(lo) && !std::isfinite(hi)) lo = 0, hi = 1;
  if (!std::isfinite(lo)) lo = hi - 1;
  if (!std::isfinite(hi)) hi = lo + 1;
  if (hi - lo <= 0) {
    const double pad = lo == 0 ? 1.0 : std::abs(lo) * 0.1;
    if (!fixed_lo) lo -= pad;
    if (!fixed_hi || hi - lo <= 0) hi = lo + 2 * pad;
  }
  s.step = nice_step(hi - lo, target_ticks);
  if (!fixed_lo) lo = std::floor(lo / s.step + 1e-9) * s.step;
  if (!fixed_hi) hi = std::ceil(hi / s.step - 1e-9) * s.step;
  s.lo = lo;
  s.hi = hi;
  const double first = std::ceil(lo / s.step - 1e-9);
  for (double k = first;; k += 1) {
    const double v = k * s.step;
    if (v > hi + s.step * 1e-9) break;
    s.major.push_back(std::abs(v) < s.step * 1e-9 ? 0.0 : v);
    if (s.major.size() > 200) break;
  }
  return s;
}

std::string tick_label(const Scale& s, double v) {
  char buf[48];
  if (s.log) {
    const double value = std::pow(10.0, v);
    const double e = std::round(v);
    if (std::abs(v - e) < 1e-9 && (e >= 5 || e <= -4)) std::snprintf(buf, sizeof buf, "1e%d", int(e));
    else std::snprintf(buf, sizeof buf, "%.6g", value);
    return buf;
  }
  const double mag = std::max(std::abs(s.lo), std::abs(s.hi));
  if (mag >= 1e6 || (s.step < 1e-4 && mag < 1e-3)) {
    std::snprintf(buf, sizeof buf, "%.3g", v);
  } else {
    // As many decimals as the tick step needs to be written exactly (0.25 -> 2, 250 -> 0).
    int decimals = 0;
    for (double scaled = s.step; decimals < 10; ++decimals, scaled *= 10)
      if (std::abs(scaled - std::round(scaled)) < 1e-6 * std::max(1.0, scaled)) break;
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  }
  return buf;
}

class Painter {
 public:
  Painter(int w, int h)
      : surface_(cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h), &cairo_surface_destroy),
        cr_(cairo_create(surface_.get()), &cairo_destroy) {
    if (cairo_surface_status(surface_.get()) != CAIRO_STATUS_SUCCESS)
      throw std::runtime_error("kudaku_chart: cannot create a surface");
    cairo_set_source_rgb(cr(), 1, 1, 1);
    cairo_paint(cr());
    cairo_select_font_face(cr(), "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    // Fixed font options, so the output does not follow the environment's defaults.
    cairo_font_options_t* fo = cairo_font_options_create();
    cairo_font_options_set_antialias(fo, CAIRO_ANTIALIAS_GRAY);
    cairo_font_options_set_hint_style(fo, CAIRO_HINT_STYLE_NONE);
    cairo_font_options_set_hint_metrics(fo, CAIRO_HINT_METRICS_OFF);
    cairo_set_font_options(cr(), fo);
    cairo_font_options_destroy(fo);
  }
  cairo_t* cr() { return cr_.get(); }

  void color(const Color& c) { cairo_set_source_rgb(cr(), c.r, c.g, c.b); }

  double text_width(const std::string& s, double size) {
    cairo_set_font_size(cr(), size);
    cairo_text_extents_t e;
    cairo_text_extents(cr(), s.c_str(), &e);
    return e.x_advance;
  }

  // Text with its anchor at (x, y): ax, ay in [0, 1] pick the point of the text's box (0, 0 =
  // left and top; 0.5 = centre). angle in radians, counter-clockwise negative as in cairo.
  void text(const std::string& s, double x, double y, double size, double ax, double ay,
            bool bold = false, double angle = 0) {
    if (s.empty()) return;
    cairo_save(cr());
    cairo_select_font_face(cr(), "sans-serif", CAIRO_FONT_SLANT_NORMAL,
                           bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr(), size);
    cairo_font_extents_t fe;
    cairo_font_extents(cr(), &fe);
    cairo_text_extents_t te;
    cairo_text_extents(cr(), s.c_str(), &te);
    cairo_translate(cr(), x, y);
    cairo_rotate(cr(), angle);
    const double h = fe.ascent + fe.descent;
    cairo_move_to(cr(), -ax * te.x_advance, -ay * h + fe.ascent);
    cairo_show_text(cr(), s.c_str());
    cairo_restore(cr());
  }

  void line(double x0, double y0, double x1, double y1, double width) {
    cairo_set_line_width(cr(), width);
    cairo_move_to(cr(), x0, y0);
    cairo_line_to(cr(), x1, y1);
    cairo_stroke(cr());
  }

  std::vector<std::uint8_t> png() {
    cairo_surface_flush(surface_.get());
    std::vector<std::uint8_t> out;
    auto sink = [](void* closure, const unsigned char* data, unsigned int len) -> cairo_status_t {
      auto* v = static_cast<std::vector<std::uint8_t>*>(closure);
      v->insert(v->end(), data, data + len);
      return CAIRO_STATUS_SUCCESS;
    };
    if (cairo_surface_write_to_png_stream(surface_.get(), sink, &out) != CAIRO_STATUS_SUCCESS)
      throw std::runtime_error("kudaku_chart: PNG encoding failed");
    return out;
  }

 private:
  SurfacePtr surface_;
  ContextPtr cr_;
};

const Color kAxisColor{0.15, 0.15, 0.15};
const Color kGridColor{0.88, 0.88, 0.88};
const Color kMinorGridColor{0.94, 0.94, 0.94};
const Color kTextColor{0.1, 0.1, 0.1};

// Frame, grid and ticks of one plot rectangle. Left axis always; right axis when `right`.
void draw_axes(Painter& p, const Rect& r, const Scale& xs, const Scale& ys, const Scale* y2s,
               bool x_labels, const Axis& yaxis, const Axis* y2axis) {
  cairo_t* cr = p.cr();
  // Grid from the left axis (and x).
  for (double v : ys.minor) {
    const double y = std::round(r.y + r.h * (1 - (v - ys.lo) / (ys.hi - ys.lo))) + 0.5;
    p.color(kMinorGridColor);
    p.line(r.x, y, r.x + r.w, y, 1);
  }
  for (double v : xs.minor) {
    const double x = std::round(r.x + r.w * (v - xs.lo) / (xs.hi - xs.lo)) + 0.5;
    p.color(kMinorGridColor);
    p.line(x, r.y, x, r.y + r.h, 1);
  }
  for (double v : ys.major) {
    const double y = std::round(r.y + r.h * (1 - (v - ys.lo) / (ys.hi - ys.lo))) + 0.5;
    p.color(kGridColor);
    p.line(r.x, y, r.x + r.w, y, 1);
    p.color(kAxisColor);
    p.line(r.x - 5, y, r.x, y, 1);
    p.color(kTextColor);
    p.text(tick_label(ys, v), r.x - 8, y, kTickSize, 1.0, 0.5);
  }
  for (double v : xs.major) {
    const double x = std::round(r.x + r.w * (v - xs.lo) / (xs.hi - xs.lo)) + 0.5;
    p.color(kGridColor);
    p.line(x, r.y, x, r.y + r.h, 1);
    p.color(kAxisColor);
    p.line(x, r.y + r.h, x, r.y + r.h + 5, 1);
    if (x_labels) {
      p.color(kTextColor);
      p.text(tick_label(xs, v), x, r.y + r.h + 8, kTickSize, 0.5, 0.0);
    }
  }
  if (y2s) {
    for (double v : y2s->major) {
      const double y = std::round(r.y + r.h * (1 - (v - y2s->lo) / (y2s->hi - y2s->lo))) + 0.5;
      p.color(kAxisColor);
      p.line(r.x + r.w, y, r.x + r.w + 5, y, 1);
      p.color(kTextColor);
      p.text(tick_label(*y2s, v), r.x + r.w + 8, y, kTickSize, 0.0, 0.5);
    }
  }
  p.color(kAxisColor);
  cairo_set_line_width(cr, 1);
  cairo_rectangle(cr, std::round(r.x) + 0.5, std::round(r.y) + 0.5, std::round(r.w),
                  std::round(r.h));
  cairo_stroke(cr);
  // Axis labels, rotated along the axis.
  p.color(kTextColor);
  double widest = 0;
  for (double v : ys.major) widest = std::max(widest, p.text_width(tick_label(ys, v), kTickSize));
  p.text(yaxis.label, r.x - 14 - widest, r.y + r.h / 2, kLabelSize, 0.5, 1.0, false, -M_PI / 2);
  if (y2s && y2axis) {
    double widest2 = 0;
    for (double v : y2s->major)
      widest2 = std::max(widest2, p.text_width(tick_label(*y2s, v), kTickSize));
    p.text(y2axis->label, r.x + r.w + 14 + widest2, r.y + r.h / 2, kLabelSize, 0.5, 1.0, false,
           M_PI / 2);
  }
}

struct LegendEntry {
  std::string name;
  Color color;
  double width = 1.5;
  bool dashed = false;
  bool box = false;   // a filled box (histogram bars) instead of a line sample
  bool dot = false;   // a dot (point series)
};

void draw_legend_entry(Painter& p, const LegendEntry& e, double x, double cy);

void draw_legend(Painter& p, const Rect& r, Legend where, const std::vector<LegendEntry>& entries) {
  if (where == Legend::kNone || where == Legend::kAbove || entries.empty()) return;
  cairo_t* cr = p.cr();
  const double row = kLegendSize + 6, sample = 26, pad = 8;
  double w = 0;
  for (const auto& e : entries) w = std::max(w, p.text_width(e.name, kLegendSize));
  w += sample + 3 * pad;
  const double h = row * double(entries.size()) + pad;
  const bool right = where == Legend::kTopRight || where == Legend::kBottomRight;
  const bool top = where == Legend::kTopRight || where == Legend::kTopLeft;
  const double x = right ? r.x + r.w - w - 8 : r.x + 8;
  const double y = top ? r.y + 8 : r.y + r.h - h - 8;
  cairo_set_source_rgba(cr, 1, 1, 1, 0.88);
  cairo_rectangle(cr, std::round(x) + 0.5, std::round(y) + 0.5, std::round(w), std::round(h));
  cairo_fill_preserve(cr);
  p.color({0.7, 0.7, 0.7});
  cairo_set_line_width(cr, 1);
  cairo_stroke(cr);
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const auto& e = entries[i];
    const double cy = y + pad / 2 + row * (double(i) + 0.5);
    draw_legend_entry(p, e, x + pad, cy);
  }
}

// Legend::kAbove: entries flow left to right in rows across `width`; returns each entry's
// (row, x offset) and the number of rows.
struct Flow {
  std::vector<std::pair<int, double>> at;
  int rows = 0;
};
constexpr double kSample = 26, kPad = 8, kRow = kLegendSize + 6;
Flow flow_legend(Painter& p, const std::vector<LegendEntry>& entries, double width) {
  Flow f;
  double x = 0;
  int row = 0;
  for (const auto& e : entries) {
    const double w = kSample + kPad + p.text_width(e.name, kLegendSize) + 2.5 * kPad;
    if (x > 0 && x + w > width) {
      ++row;
      x = 0;
    }
    f.at.emplace_back(row, x);
    x += w;
  }
  f.rows = entries.empty() ? 0 : row + 1;
  return f;
}

void draw_legend_entry(Painter& p, const LegendEntry& e, double x, double cy) {
  cairo_t* cr = p.cr();
  p.color(e.color);
  if (e.box) {
    cairo_rectangle(cr, x, cy - 5, kSample, 10);
    cairo_fill(cr);
  } else if (e.dot) {
    cairo_arc(cr, x + kSample / 2, cy, 2.5, 0, 2 * M_PI);
    cairo_fill(cr);
  } else {
    if (e.dashed) {
      const double d[] = {6, 3};
      cairo_set_dash(cr, d, 2, 0);
    }
    p.line(x, cy, x + kSample, cy, std::max(e.width, 1.5));
    cairo_set_dash(cr, nullptr, 0, 0);
  }
  p.color(kTextColor);
  p.text(e.name, x + kPad + kSample, cy, kLegendSize, 0.0, 0.5);
}

void draw_series(Painter& p, const Rect& r, const Scale& xs, const Scale& ys, const Series& s,
                 const Color& c) {
  cairo_t* cr = p.cr();
  cairo_save(cr);
  cairo_rectangle(cr, r.x, r.y, r.w, r.h);
  cairo_clip(cr);
  p.color(c);
  cairo_set_line_width(cr, s.line_width_px);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  if (s.dashed) {
    const double d[] = {6, 3};
    cairo_set_dash(cr, d, 2, 0);
  }
  auto px = [&](double v) { return r.x + r.w * xs.frac(v); };
  auto py = [&](double v) { return r.y + r.h * (1 - ys.frac(v)); };
  const std::size_t n = s.x.size();
  if (s.style == Style::kPoints) {
    for (std::size_t i = 0; i < n; ++i) {
      if (!xs.drawable(s.x[i]) || !ys.drawable(s.y[i])) continue;
      cairo_arc(cr, px(s.x[i]), py(s.y[i]), std::max(1.5, s.line_width_px), 0, 2 * M_PI);
      cairo_fill(cr);
    }
  } else {
    bool open = false;
    for (std::size_t i = 0; i < n; ++i) {
      const bool ok = xs.drawable(s.x[i]) && ys.drawable(s.y[i]);
      if (!ok) {
        open = false;
        continue;
      }
      const double x = px(s.x[i]), y = py(s.y[i]);
      if (!open) {
        cairo_move_to(cr, x, y);
        open = true;
      } else if (s.style == Style::kStep) {
        double cx, cy;
        cairo_get_current_point(cr, &cx, &cy);
        cairo_line_to(cr, x, cy);
        cairo_line_to(cr, x, y);
      } else {
        cairo_line_to(cr, x, y);
      }
      // A post-step's last value holds to the next x; without one it holds for nothing.
    }
    cairo_stroke(cr);
  }
  cairo_restore(cr);
}

void check_size(int w, int h) {
  if (w < 200 || h < 150 || w > 20000 || h > 20000)
    throw std::invalid_argument("kudaku_chart: image size must be 200x150 to 20000x20000 px");
}

void extend(double& lo, double& hi, double v) {
  if (!std::isfinite(v)) return;
  if (!(v >= lo)) lo = std::isfinite(lo) ? std::min(lo, v) : v;
  if (!(v <= hi)) hi = std::isfinite(hi) ? std::max(hi, v) : v;
}

void save(const std::vector<std::uint8_t>& bytes, const std::string& path) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw std::runtime_error("kudaku_chart: cannot open " + path + " for writing");
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!f) throw std::runtime_error("kudaku_chart: cannot write " + path);
}

}  // namespace

Color palette(std::size_t i) {
  static const Color colors[] = {
      {0.122, 0.467, 0.706}, {1.000, 0.498, 0.055}, {0.173, 0.627, 0.173},
      {0.839, 0.153, 0.157}, {0.580, 0.404, 0.741}, {0.549, 0.337, 0.294},
      {0.890, 0.467, 0.761}, {0.498, 0.498, 0.498}, {0.737, 0.741, 0.133},
      {0.090, 0.745, 0.812}};
  return colors[i % 10];
}

Histogram histogram_from_samples(std::span<const double> samples, double bin_width,
                                 double origin) {
  if (!(bin_width > 0) || !std::isfinite(bin_width) || !std::isfinite(origin))
    throw std::invalid_argument("kudaku_chart: bin width must be positive and finite");
  Histogram h;
  double lo = kNaN, hi = kNaN;
  for (double v : samples) extend(lo, hi, v);
  if (!std::isfinite(lo)) {
    h.edges = {origin, origin + bin_width};
    h.counts = {0};
    return h;
  }
  const double k0 = std::floor((lo - origin) / bin_width);
  double k1 = std::floor((hi - origin) / bin_width) + 1;
  if (k1 - k0 > 1e6) throw std::invalid_argument("kudaku_chart: more than 1e6 bins");
  if (k1 <= k0) k1 = k0 + 1;
  const auto bins = static_cast<std::size_t>(k1 - k0);
  h.edges.resize(bins + 1);
  for (std::size_t i = 0; i <= bins; ++i) h.edges[i] = origin + (k0 + double(i)) * bin_width;
  h.counts.assign(bins, 0.0);
  for (double v : samples) {
    if (!std::isfinite(v)) continue;
    auto i = static_cast<long long>(std::floor((v - origin) / bin_width) - k0);
    i = std::clamp<long long>(i, 0, static_cast<long long>(bins) - 1);
    h.counts[static_cast<std::size_t>(i)] += 1;
  }
  return h;
}

double percentile(std::span<const double> samples, double p) {
  std::vector<double> v;
  v.reserve(samples.size());
  for (double s : samples)
    if (std::isfinite(s)) v.push_back(s);
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  p = std::clamp(p, 0.0, 100.0);
  const double rank = std::ceil(p / 100.0 * double(v.size()));
  const auto i = static_cast<std::size_t>(std::max(1.0, rank)) - 1;
  return v[std::min(i, v.size() - 1)];
}

std::vector<std::uint8_t> render_png(const LineChart& chart) {
  check_size(chart.width_px, chart.height_px);
  std::vector<Panel> panels = chart.panels;
  if (panels.empty()) panels.emplace_back();
  for (const Series& s : chart.series) {
    if (s.x.size() != s.y.size())
      throw std::invalid_argument("kudaku_chart: series '" + s.name + "' has x and y of different sizes");
    if (s.panel >= panels.size())
      throw std::invalid_argument("kudaku_chart: series '" + s.name + "' names a panel that does not exist");
  }
  double total_weight = 0;
  for (const Panel& pn : panels) {
    if (!(pn.height_weight > 0)) throw std::invalid_argument("kudaku_chart: panel weight must be positive");
    total_weight += pn.height_weight;
  }

  // Data extents.
  double xlo = kNaN, xhi = kNaN;
  std::vector<double> ylo(panels.size(), kNaN), yhi(panels.size(), kNaN);
  std::vector<double> y2lo(panels.size(), kNaN), y2hi(panels.size(), kNaN);
  std::vector<bool> has_y2(panels.size(), false);
  for (const Series& s : chart.series) {
    const Axis& ya = s.right_axis ? panels[s.panel].y2 : panels[s.panel].y;
    double& lo = s.right_axis ? y2lo[s.panel] : ylo[s.panel];
    double& hi = s.right_axis ? y2hi[s.panel] : yhi[s.panel];
    if (s.right_axis) has_y2[s.panel] = true;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      const bool xok = std::isfinite(s.x[i]) && (!chart.x.log || s.x[i] > 0);
      const bool yok = std::isfinite(s.y[i]) && (!ya.log || s.y[i] > 0);
      if (!xok || !yok) continue;
      extend(xlo, xhi, s.x[i]);
      extend(lo, hi, s.y[i]);
    }
  }

  Painter p(chart.width_px, chart.height_px);
  std::vector<Color> colors;
  std::size_t series_index = 0;
  for (const Series& s : chart.series) colors.push_back(s.color ? *s.color : palette(series_index++));
  std::vector<std::vector<LegendEntry>> entries(panels.size());
  for (std::size_t i = 0; i < chart.series.size(); ++i) {
    const Series& s = chart.series[i];
    if (!s.name.empty())
      entries[s.panel].push_back(
          {s.name, colors[i], s.line_width_px, s.dashed, false, s.style == Style::kPoints});
  }
  const bool any_y2 = std::find(has_y2.begin(), has_y2.end(), true) != has_y2.end();
  const double left = 88, right = any_y2 ? 88 : 28;
  const double top = chart.title.empty() ? 20 : 46, bottom = chart.x.label.empty() ? 40 : 62;
  const double gap = 16;
  const double plot_w = chart.width_px - left - right;
  std::vector<Flow> flows(panels.size());
  double above = 0;  // height taken by legends above their panels
  for (std::size_t k = 0; k < panels.size(); ++k) {
    if (panels[k].legend != Legend::kAbove) continue;
    flows[k] = flow_legend(p, entries[k], plot_w);
    above += kRow * flows[k].rows + 4;
  }
  const double plot_h = chart.height_px - top - bottom - gap * double(panels.size() - 1) - above;
  if (plot_w < 50 || plot_h < 30 * double(panels.size()))
    throw std::invalid_argument("kudaku_chart: image too small for its panels");

  Scale xs = make_scale(chart.x, xlo, xhi, static_cast<int>(plot_w / 100));

  p.color(kTextColor);
  p.text(chart.title, chart.width_px / 2.0, 12, kTitleSize, 0.5, 0.0, true);

  double y = top;
  for (std::size_t k = 0; k < panels.size(); ++k) {
    const Panel& pn = panels[k];
    if (pn.legend == Legend::kAbove && flows[k].rows > 0) {
      for (std::size_t i = 0; i < entries[k].size(); ++i)
        draw_legend_entry(p, entries[k][i], left + flows[k].at[i].second,
                          y + kRow * (flows[k].at[i].first + 0.5));
      y += kRow * flows[k].rows + 4;
    }
    const Rect r{left, y, plot_w, plot_h * pn.height_weight / total_weight};
    const int yt = std::max(2, static_cast<int>(r.h / 55));
    const Scale ys = make_scale(pn.y, ylo[k], yhi[k], yt);
    const Scale y2s = make_scale(pn.y2, y2lo[k], y2hi[k], yt);
    const bool last = k + 1 == panels.size();
    draw_axes(p, r, xs, ys, has_y2[k] ? &y2s : nullptr, last, pn.y, has_y2[k] ? &pn.y2 : nullptr);
    for (std::size_t i = 0; i < chart.series.size(); ++i) {
      const Series& s = chart.series[i];
      if (s.panel == k) draw_series(p, r, xs, s.right_axis ? y2s : ys, s, colors[i]);
    }
    draw_legend(p, r, pn.legend, entries[k]);
    y += r.h + gap;
  }
  p.color(kTextColor);
  p.text(chart.x.label, left + plot_w / 2, chart.height_px - 8, kLabelSize, 0.5, 1.0);
  return p.png();
}

std::vector<std::uint8_t> render_png(const Histogram& hist) {
  check_size(hist.width_px, hist.height_px);
  if (hist.edges.size() != hist.counts.size() + 1 || hist.counts.empty())
    throw std::invalid_argument("kudaku_chart: a histogram needs counts.size() + 1 bin edges");
  for (std::size_t i = 0; i + 1 < hist.edges.size(); ++i)
    if (!(hist.edges[i + 1] > hist.edges[i]) || !std::isfinite(hist.edges[i + 1]) ||
        !std::isfinite(hist.edges[i]))
      throw std::invalid_argument("kudaku_chart: bin edges must be finite and strictly increasing");

  double clo = kNaN, chi = kNaN;
  for (double c : hist.counts)
    if (!hist.y.log || c > 0) extend(clo, chi, c);
  Axis yaxis = hist.y;
  if (!yaxis.log && !yaxis.min) yaxis.min = 0.0;
  double xlo = hist.edges.front(), xhi = hist.edges.back();
  for (const Marker& m : hist.markers) extend(xlo, xhi, m.x);

  Painter p(hist.width_px, hist.height_px);
  const double left = 88, right = 28;
  const double top = hist.title.empty() ? 20 : 46, bottom = hist.x.label.empty() ? 40 : 62;
  const Rect r{left, top, hist.width_px - left - right, hist.height_px - top - bottom};
  const Scale xs = make_scale(hist.x, xlo, xhi, static_cast<int>(r.w / 100));
  const Scale ys = make_scale(yaxis, clo, chi, std::max(2, static_cast<int>(r.h / 55)));

  p.color(kTextColor);
  p.text(hist.title, hist.width_px / 2.0, 12, kTitleSize, 0.5, 0.0, true);
  draw_axes(p, r, xs, ys, nullptr, true, yaxis, nullptr);

  cairo_t* cr = p.cr();
  cairo_save(cr);
  cairo_rectangle(cr, r.x, r.y, r.w, r.h);
  cairo_clip(cr);
  const double base = r.y + r.h;
  for (std::size_t i = 0; i < hist.counts.size(); ++i) {
    const double c = hist.counts[i];
    if (!ys.drawable(c) || c == 0) continue;
    const double x0 = r.x + r.w * xs.frac(hist.edges[i]);
    const double x1 = r.x + r.w * xs.frac(hist.edges[i + 1]);
    const double yt = r.y + r.h * (1 - ys.frac(c));
    p.color(hist.bar_color);
    cairo_rectangle(cr, x0, yt, std::max(0.5, x1 - x0), base - yt);
    cairo_fill_preserve(cr);
    // A thin lighter outline separates neighbouring bars when they are wide enough.
    if (x1 - x0 >= 4) {
      cairo_set_source_rgb(cr, 1, 1, 1);
      cairo_set_line_width(cr, 0.6);
      cairo_stroke(cr);
    } else {
      cairo_new_path(cr);
    }
  }
  // Markers: dashed vertical lines; labels stacked downward so neighbours do not overlap.
  const double row = kLegendSize + 5;
  for (std::size_t i = 0; i < hist.markers.size(); ++i) {
    const Marker& m = hist.markers[i];
    if (!xs.drawable(m.x)) continue;
    static const Color marker_colors[] = {
        {0.70, 0.10, 0.10}, {0.20, 0.20, 0.20}, {0.13, 0.50, 0.13}, {0.45, 0.25, 0.65}};
    const Color c = m.color ? *m.color : marker_colors[i % 4];
    const double x = std::round(r.x + r.w * xs.frac(m.x)) + 0.5;
    p.color(c);
    if (m.dashed) {
      const double d[] = {6, 3};
      cairo_set_dash(cr, d, 2, 0);
    }
    p.line(x, r.y, x, r.y + r.h, 1.6);
    cairo_set_dash(cr, nullptr, 0, 0);
    const double ty = r.y + 6 + row * double(i);
    const double tw = p.text_width(m.label, kLegendSize);
    const bool flip = x + 4 + tw > r.x + r.w - 4;  // label to the left of the line near the edge
    cairo_set_source_rgba(cr, 1, 1, 1, 0.85);
    cairo_rectangle(cr, flip ? x - 6 - tw : x + 2, ty - 1, tw + 4, row - 2);
    cairo_fill(cr);
    p.color(c);
    p.text(m.label, flip ? x - 4 : x + 4, ty, kLegendSize, flip ? 1.0 : 0.0, 0.0);
  }
  cairo_restore(cr);
  if (!hist.bar_label.empty()) {
    draw_legend(p, r, Legend::kTopRight, {{hist.bar_label, hist.bar_color, 1, false, true, false}});
  }
  p.color(kTextColor);
  p.text(hist.x.label, r.x + r.w / 2, hist.height_px - 8, kLabelSize, 0.5, 1.0);
  return p.png();
}

void write_png(const LineChart& chart, const std::string& path) { save(render_png(chart), path); }
void write_png(const Histogram& hist, const std::string& path) { save(render_png(hist), path); }

}  // namespace kudaku::chart
