#include "kudaku_client/stats.hpp"

#include <algorithm>
#include <cmath>

namespace kudaku::client {

namespace {
// Nearest rank (1-based) of percentile p among n samples.
uint64_t nearest_rank(double p, uint64_t n) {
  const double clamped = std::clamp(p, 0.0, 100.0);
  const auto r = static_cast<uint64_t>(std::ceil(clamped / 100.0 * static_cast<double>(n)));
  return std::clamp<uint64_t>(r, 1, n);
}
}  // namespace

double percentile_sorted(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return 0.0;
  return sorted[nearest_rank(p, sorted.size()) - 1];
}

LatencyHistogram::LatencyHistogram(uint32_t range_us) : bins_(std::max<uint32_t>(range_us, 1) + 1) {}

void LatencyHistogram::add(int64_t ns) noexcept {
  if (ns < 0) ns = 0;
  const auto us = static_cast<uint64_t>(ns / 1000);
  const std::size_t overflow_bin = bins_.size() - 1;
  ++bins_[us < overflow_bin ? us : overflow_bin];
  if (count_ == 0 || ns > max_ns_) max_ns_ = ns;
  if (ns < min_ns_) min_ns_ = ns;
  sum_ns_ += static_cast<double>(ns);
  ++count_;
}

int64_t LatencyHistogram::percentile_ns(double p) const noexcept {
  if (count_ == 0) return 0;
  const uint64_t rank = nearest_rank(p, count_);
  uint64_t seen = 0;
  for (std::size_t i = 0; i < bins_.size(); ++i) {
    seen += bins_[i];
    if (seen >= rank) {
      if (i == bins_.size() - 1) return max_ns_;
      return std::min<int64_t>(static_cast<int64_t>(i + 1) * 1000, max_ns_);
    }
  }
  return max_ns_;
}

}  // namespace kudaku::client
