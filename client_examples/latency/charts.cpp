// The PNG charts of kudaku-latency, drawn with kudaku_chart (tools/chart).
#include "latency/report.hpp"

#include "chart/chart.hpp"

#include <cstdio>

namespace kudaku::latency {

namespace {

std::string us_label(const char* what, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s %.0f us", what, v);
  return buf;
}

}  // namespace

void write_charts(const LatencyResult& r, const std::string& prefix) {
  namespace ch = kudaku::chart;
  const std::string mode = mode_name(r.mode);
  char title[200];

  ch::Histogram h = ch::histogram_from_samples(r.traces.latency_us, 10.0);
  std::snprintf(title, sizeof title,
                "pose-to-force latency, %s mode (%llu commands, %.0f s)%s", mode.c_str(),
                static_cast<unsigned long long>(r.latency.count), r.duration_s,
                r.mode == Mode::kLocked ? (", lead " + std::to_string(static_cast<int>(r.lead_us)) + " us").c_str() : "");
  h.title = title;
  h.x.label = "feedback receive - command sample time [us] (10 us bins)";
  h.y.label = "commands";
  h.y.log = true;
  h.bar_label = "commands";
  h.markers = {{.x = r.latency.p50, .label = us_label("p50", r.latency.p50)},
               {.x = r.latency.p99, .label = us_label("p99", r.latency.p99)},
               {.x = r.latency.max, .label = us_label("max", r.latency.max)}};
  ch::write_png(h, prefix + "_histogram.png");

  ch::LineChart c;
  std::snprintf(title, sizeof title, "%s mode over the run", mode.c_str());
  c.title = title;
  c.x.label = "time since the end of the warm-up [s]";
  c.panels = {ch::Panel{.y = {.label = "pose-to-force [us]", .log = true}},
              ch::Panel{.y = {.label = "server [us]", .log = true}}};
  c.series.push_back({.name = "pose-to-force latency",
                      .x = r.traces.latency_t,
                      .y = r.traces.latency_us,
                      .style = ch::Style::kPoints});
  if (!r.traces.lead_t.empty())
    c.series.push_back({.name = "lead (locked)",
                        .x = r.traces.lead_t,
                        .y = r.traces.lead_us,
                        .style = ch::Style::kStep});
  c.series.push_back({.name = "wake lateness",
                      .x = r.traces.status_t,
                      .y = r.traces.wake_lateness_us,
                      .panel = 1,
                      .style = ch::Style::kPoints});
  c.series.push_back({.name = "step compute",
                      .x = r.traces.status_t,
                      .y = r.traces.step_compute_us,
                      .panel = 1,
                      .style = ch::Style::kPoints});
  c.height_px = 600;
  ch::write_png(c, prefix + "_timeline.png");
}

}  // namespace kudaku::latency
