// kudaku_chart: small PNG charts drawn with cairo, for the measurement pages under docs/.
//
// #include "chart/chart.hpp" and link kudaku_chart. Two kinds of chart, each a plain struct that
// is filled in and handed to render_png() (bytes in memory) or write_png() (a file):
//
//   LineChart — one or more named series (x, y) drawn as lines, post-steps or points, over one
//               or more panels stacked vertically that share the x axis. Each panel has a left y
//               axis and an optional right one (Series::right_axis), each linear or log.
//   Histogram — bars over bin edges with counts (or built from raw samples with
//               histogram_from_samples), linear or log counts, and vertical marker lines with
//               labels (p50, p99, a deadline, ...).
//
// Example: step time and contact candidates over simulated time, two stacked panels.
//
//   using namespace kudaku::chart;
//   LineChart c;
//   c.title = "pattern (d)";
//   c.x.label = "simulated time [s]";
//   c.panels = {Panel{.y = {.label = "step [us]"}},
//               Panel{.y = {.label = "candidates"}, .y2 = {.label = "CG iterations"}}};
//   c.series.push_back({.name = "total", .x = t, .y = total_us});
//   c.series.push_back({.name = "solve", .x = t, .y = solve_us});
//   c.series.push_back({.name = "candidates", .x = t, .y = cand, .panel = 1});
//   c.series.push_back({.name = "CG", .x = t, .y = cg, .panel = 1, .right_axis = true,
//                       .style = Style::kStep});
//   write_png(c, "docs/images/trace.png");
//
//   Histogram h = histogram_from_samples(step_us, /*bin_width=*/10.0);
//   h.title = "step time"; h.x.label = "[us]"; h.y.log = true;
//   h.markers = {{.x = p50, .label = "p50 161 us"}, {.x = p99, .label = "p99 237 us"}};
//   write_png(h, "hist.png");
//
// Rules:
// - Sized for about 1000 x 500 px (the defaults); text sizes are in pixels and do not scale.
// - Deterministic: the same chart gives the same PNG bytes (no time stamps, no randomness; tick
//   labels are formatted with the "C" locale's snprintf rules, so do not call setlocale with a
//   different LC_NUMERIC in a program that needs the same bytes everywhere).
// - Colours come from a fixed palette in series order unless Series::color is set.
// - Points whose x or y is not finite, or y <= 0 on a log axis, are not drawn: a line breaks
//   there. An axis range is taken from the data unless Axis::min / Axis::max are set; a linear
//   auto range is widened to round tick values; a log one to whole decades.
// - Invalid input (x and y of different sizes, a panel index out of range, bin edges not
//   increasing, a non-positive bin width, a size under 200 x 150 px) throws
//   std::invalid_argument; a file that cannot be written throws std::runtime_error.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace kudaku::chart {

/// An RGB colour, each component in [0, 1].
struct Color {
  double r = 0, g = 0, b = 0;
};

/// The i-th colour of the fixed palette (wraps around after 10).
Color palette(std::size_t i);

struct Axis {
  std::string label{};
  bool log = false;               ///< base-10 logarithmic scale
  std::optional<double> min{};    ///< fixed lower end; else from the data
  std::optional<double> max{};    ///< fixed upper end; else from the data
};

/// Where a panel's legend goes: in a corner inside the plot, or kAbove: in rows between the
/// panel and what is above it (the panel gets shorter), so no data is hidden.
enum class Legend { kTopRight, kTopLeft, kBottomRight, kBottomLeft, kAbove, kNone };

/// One panel of a LineChart; panels are stacked top to bottom and share the x axis.
struct Panel {
  Axis y{};                       ///< left y axis
  Axis y2{};                      ///< right y axis, drawn when a series of the panel uses it
  Legend legend = Legend::kTopRight;
  double height_weight = 1.0;     ///< share of the plot height relative to the other panels
};

enum class Style {
  kLine,    ///< straight segments between consecutive points
  kStep,    ///< post-step: y[i] holds from x[i] to x[i+1]
  kPoints,  ///< a small dot per point, no line
};

struct Series {
  std::string name{};             ///< legend text; an empty name is left out of the legend
  std::vector<double> x{}, y{};   ///< same size; x need not be sorted for kPoints
  std::size_t panel = 0;          ///< index into LineChart::panels
  bool right_axis = false;        ///< drawn against the panel's y2 axis
  Style style = Style::kLine;
  std::optional<Color> color{};   ///< default: palette(index of the series)
  double line_width_px = 1.5;
  bool dashed = false;
};

struct LineChart {
  std::string title{};
  Axis x{};
  /// At least one panel is drawn: an empty list means a single default Panel.
  std::vector<Panel> panels{};
  std::vector<Series> series{};
  int width_px = 1000;
  int height_px = 500;
};

/// A vertical line across a histogram with a label at its top.
struct Marker {
  double x = 0;
  std::string label{};
  std::optional<Color> color{};   ///< default: dark red, dark grey, green, purple, ...
  bool dashed = true;
};

struct Histogram {
  std::string title{};
  Axis x{};                       ///< range defaults to the first and last bin edge
  Axis y{};                       ///< counts; y.log draws empty bins as nothing
  std::vector<double> edges{};    ///< bin edges, strictly increasing; counts.size() + 1 of them
  std::vector<double> counts{};   ///< per bin
  std::vector<Marker> markers{};
  Color bar_color = {0.27, 0.51, 0.71};
  std::string bar_label{};        ///< legend text for the bars; empty: no legend
  int width_px = 1000;
  int height_px = 500;
};

/// Bins of width `bin_width` aligned to `origin` (edges origin + k * bin_width) covering every
/// finite sample; non-finite samples are ignored. Fills edges and counts; the rest is default.
Histogram histogram_from_samples(std::span<const double> samples, double bin_width,
                                 double origin = 0.0);

/// The p-th percentile (p in [0, 100]) by the nearest-rank rule on the finite samples: the
/// smallest sample with at least p % of the samples at or below it (p = 0: the minimum). NaN for
/// no finite sample.
double percentile(std::span<const double> samples, double p);

/// The chart as PNG bytes.
std::vector<std::uint8_t> render_png(const LineChart& chart);
std::vector<std::uint8_t> render_png(const Histogram& hist);

/// The chart written to `path` as PNG.
void write_png(const LineChart& chart, const std::string& path);
void write_png(const Histogram& hist, const std::string& path);

}  // namespace kudaku::chart
