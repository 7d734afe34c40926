#include "kudaku_client/lead_controller.hpp"

#include <algorithm>
#include <cmath>

namespace kudaku::client {

LeadController::LeadController(const LeadConfig& config) noexcept : config_(config) {
  config_.min_ns = std::max<int64_t>(config_.min_ns, 0);
  config_.max_ns = std::max(config_.max_ns, config_.min_ns);
  config_.initial_ns = std::clamp(config_.initial_ns, config_.min_ns, config_.max_ns);
  config_.probe_ns = std::max<int64_t>(config_.probe_ns, 0);
  config_.miss_cost_ns = std::max<int64_t>(config_.miss_cost_ns, 0);
  if (!(config_.step_ns >= 0)) config_.step_ns = 0;
  if (!(config_.backoff_gain >= 1)) config_.backoff_gain = 1;
  config_.window = std::max<uint32_t>(config_.window, 1);
  lead_ns_ = static_cast<double>(config_.initial_ns);
}

int LeadController::arm_of(uint64_t seq) const noexcept {
  if (config_.probe_ns == 0) return 0;
  // splitmix64's finaliser: consecutive seqs get unrelated bits.
  uint64_t z = seq + 0x9e3779b97f4a7c15ull;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  z ^= z >> 31;
  return (z & 1) != 0 ? 1 : -1;
}

int64_t LeadController::lead_ns() const noexcept { return std::llround(lead_ns_); }

int64_t LeadController::lead_for(int arm) const noexcept {
  const int64_t a = arm > 0 ? 1 : arm < 0 ? -1 : 0;
  return std::max<int64_t>(lead_ns() + a * config_.probe_ns, 0);
}

double LeadController::miss_ratio(int arm) const noexcept {
  return arm < 0 ? shorter_.miss : longer_.miss;
}

void LeadController::Arm::add(bool missed, uint32_t window) noexcept {
  ++n;
  // A running mean until the window is full, then an exponential moving average over it.
  const double alpha = 1.0 / static_cast<double>(std::min<uint64_t>(n, window));
  miss += alpha * ((missed ? 1.0 : 0.0) - miss);
}

void LeadController::record(int arm_id, bool made) noexcept {
  if (made) ++made_; else ++missed_;
  if (config_.probe_ns == 0 || arm_id == 0) {
    longer_.add(!made, config_.window);  // a fixed lead: only the statistics
    return;
  }
  arm(arm_id).add(!made, config_.window);
  if (arm_id > 0) longer_run_ = made ? 0 : longer_run_ + 1;
  if (shorter_.n == 0 || longer_.n == 0) return;
  const double max_backoff = -config_.backoff_gain;
  double g;
  if (longer_.miss > 0.5 || longer_run_ >= kBelowBulkRun) {
    g = max_backoff;  // below the bulk of the delays: both arms miss, their difference says nothing
    ++below_bulk_;
  } else {
    g = 1.0 - static_cast<double>(config_.miss_cost_ns) * (shorter_.miss - longer_.miss) /
                  (2.0 * static_cast<double>(config_.probe_ns));
    g = std::clamp(g, max_backoff, 1.0 + config_.backoff_gain);
  }
  gradient_ = g;
  lead_ns_ -= config_.step_ns * g;
  lead_ns_ = std::clamp(lead_ns_, static_cast<double>(config_.min_ns),
                        static_cast<double>(config_.max_ns));
}

}  // namespace kudaku::client
