// kudaku_chart: PNGs come out, have the requested size, and the same chart gives the same bytes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <vector>

#include "chart/chart.hpp"

namespace {

using namespace kudaku::chart;

// Width and height from the PNG's IHDR chunk (big-endian, right after the signature).
std::pair<std::uint32_t, std::uint32_t> png_size(const std::vector<std::uint8_t>& b) {
  auto be32 = [&](std::size_t i) {
    return std::uint32_t(b[i]) << 24 | std::uint32_t(b[i + 1]) << 16 |
           std::uint32_t(b[i + 2]) << 8 | std::uint32_t(b[i + 3]);
  };
  return {be32(16), be32(20)};
}

bool is_png(const std::vector<std::uint8_t>& b) {
  static const std::uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  return b.size() > 33 && std::equal(sig, sig + 8, b.begin());
}

LineChart two_panel_chart() {
  LineChart c;
  c.title = "step time and contact candidates";
  c.x.label = "simulated time [s]";
  c.panels = {Panel{.y = {.label = "step [us]", .log = true}},
              Panel{.y = {.label = "candidates"}, .y2 = {.label = "CG iterations"}}};
  Series total{.name = "total"}, solve{.name = "solve", .dashed = true};
  Series cand{.name = "candidates", .panel = 1};
  Series cg{.name = "CG", .panel = 1, .right_axis = true, .style = Style::kStep};
  for (int i = 0; i < 500; ++i) {
    const double t = i * 1e-3;
    total.x.push_back(t);
    total.y.push_back(150 + 40 * std::sin(t * 20));
    solve.x.push_back(t);
    solve.y.push_back(90 + 20 * std::cos(t * 13));
    cand.x.push_back(t);
    cand.y.push_back(i < 200 ? 300 : 260);
    cg.x.push_back(t);
    cg.y.push_back(7 + (i / 50) % 4);
  }
  solve.y[100] = NAN;  // breaks the line, must not fail
  c.series = {total, solve, cand, cg};
  return c;
}

Histogram sample_histogram() {
  std::vector<double> s;
  for (int i = 0; i < 2000; ++i) s.push_back(150 + 60 * std::pow(std::sin(i * 0.37), 2) + (i % 97 == 0 ? 300 : 0));
  Histogram h = histogram_from_samples(s, 5.0);
  h.title = "step time";
  h.x.label = "step [us]";
  h.y.label = "steps";
  h.y.log = true;
  h.bar_label = "pattern (d)";
  h.markers = {{.x = percentile(s, 50), .label = "p50"}, {.x = percentile(s, 99), .label = "p99"}};
  return h;
}

TEST(Chart, LineChartIsAPngOfTheRequestedSize) {
  const auto png = render_png(two_panel_chart());
  ASSERT_TRUE(is_png(png));
  EXPECT_EQ(png_size(png), std::make_pair(1000u, 500u));
  EXPECT_GT(png.size(), 5000u);  // something was drawn beyond a blank page
}

TEST(Chart, SameChartSameBytes) {
  EXPECT_EQ(render_png(two_panel_chart()), render_png(two_panel_chart()));
  EXPECT_EQ(render_png(sample_histogram()), render_png(sample_histogram()));
}

TEST(Chart, DifferentDataDifferentBytes) {
  LineChart a = two_panel_chart(), b = two_panel_chart();
  b.series[0].y[250] += 100;
  EXPECT_NE(render_png(a), render_png(b));
}

TEST(Chart, WritesFiles) {
  const auto dir = std::filesystem::temp_directory_path() / "kudaku_test_chart";
  std::filesystem::create_directories(dir);
  const auto line = dir / "line.png", hist = dir / "hist.png";
  write_png(two_panel_chart(), line.string());
  Histogram h = sample_histogram();
  h.width_px = 800;
  h.height_px = 400;
  write_png(h, hist.string());
  std::ifstream f(hist, std::ios::binary);
  const std::vector<std::uint8_t> bytes{std::istreambuf_iterator<char>(f), {}};
  ASSERT_TRUE(is_png(bytes));
  EXPECT_EQ(png_size(bytes), std::make_pair(800u, 400u));
  EXPECT_GT(std::filesystem::file_size(line), 5000u);
  std::filesystem::remove_all(dir);
}

TEST(Chart, HistogramFromSamples) {
  const std::vector<double> s = {0.5, 1.0, 1.2, 2.9, NAN, 3.0};
  const Histogram h = histogram_from_samples(s, 1.0);
  ASSERT_EQ(h.edges, (std::vector<double>{0, 1, 2, 3, 4}));
  EXPECT_EQ(h.counts, (std::vector<double>{1, 2, 1, 1}));
}

TEST(Chart, PercentileNearestRank) {
  std::vector<double> s;
  for (int i = 1; i <= 100; ++i) s.push_back(i);
  EXPECT_EQ(percentile(s, 50), 50);
  EXPECT_EQ(percentile(s, 99), 99);
  EXPECT_EQ(percentile(s, 100), 100);
  EXPECT_EQ(percentile(s, 0), 1);
  EXPECT_TRUE(std::isnan(percentile(std::vector<double>{}, 50)));
}

TEST(Chart, InvalidInputThrows) {
  LineChart c;
  c.series.push_back({.name = "bad", .x = {1, 2}, .y = {1}});
  EXPECT_THROW(render_png(c), std::invalid_argument);
  LineChart d;
  d.series.push_back({.name = "no panel", .x = {1}, .y = {1}, .panel = 3});
  EXPECT_THROW(render_png(d), std::invalid_argument);
  Histogram h;
  h.edges = {0, 1, 1};
  h.counts = {1, 2};
  EXPECT_THROW(render_png(h), std::invalid_argument);
  EXPECT_THROW(histogram_from_samples(std::vector<double>{1.0}, 0.0), std::invalid_argument);
  LineChart tiny;
  tiny.width_px = 50;
  EXPECT_THROW(render_png(tiny), std::invalid_argument);
}

TEST(Chart, EmptyChartStillDraws) {
  // No series at all: axes with a default range.
  const auto png = render_png(LineChart{});
  EXPECT_TRUE(is_png(png));
}

}  // namespace
