#include "kudaku_client/tick_grid.hpp"

#include <algorithm>
#include <cmath>

namespace kudaku::client {

int64_t GridFit::nearest_index(int64_t t_ns) const noexcept {
  return anchor_index + std::llround((static_cast<double>(t_ns) - anchor_ns) / period_ns);
}

namespace {

// The grid index of the first deadline (rounded to ns) strictly after t_ns.
int64_t next_index_after(const GridFit& f, int64_t t_ns) noexcept {
  int64_t j = f.anchor_index +
              static_cast<int64_t>(std::floor((static_cast<double>(t_ns) - f.anchor_ns) / f.period_ns));
  // Rounding of the double arithmetic: step until the deadline is strictly after t_ns.
  while (std::llround(f.deadline_of(j)) <= t_ns) ++j;
  while (std::llround(f.deadline_of(j - 1)) > t_ns) --j;
  return j;
}

}  // namespace

int64_t GridFit::next_deadline_after(int64_t t_ns) const noexcept {
  return std::llround(deadline_of(next_index_after(*this, t_ns)));
}

int64_t GridFit::deadline_at_or_before(int64_t t_ns) const noexcept {
  return std::llround(deadline_of(next_index_after(*this, t_ns) - 1));
}

TickGridEstimator::TickGridEstimator(const TickGridConfig& config)
    : config_(config),
      idx_(std::max<std::size_t>(config.window, 4)),
      t_(idx_.size()),
      scratch_(idx_.size()) {
  config_.window = idx_.size();
  config_.min_samples = std::clamp<std::size_t>(config_.min_samples, 4, config_.window);
  config_.refit_every = std::max<std::size_t>(config_.refit_every, 1);
  config_.phase_quantile = std::clamp(config_.phase_quantile, 0.0, 1.0);
  config_.relock_after = std::max<std::size_t>(config_.relock_after, 1);
  fit_.period_ns = static_cast<double>(config_.nominal_period_ns);
}

void TickGridEstimator::restart(int64_t t_ns) noexcept {
  fit_.locked = false;
  fit_.period_ns = static_cast<double>(config_.nominal_period_ns);
  fit_.anchor_ns = static_cast<double>(t_ns);
  fit_.anchor_index = 0;
  head_ = 0;
  count_ = 0;
  since_fit_ = 0;
  consecutive_outliers_ = 0;
}

double TickGridEstimator::residual(int64_t t_ns) const noexcept {
  if (!started_) return 0.0;
  const int64_t j = fit_.nearest_index(t_ns);
  return static_cast<double>(t_ns) - fit_.deadline_of(j);
}

bool TickGridEstimator::add(int64_t t_ns) noexcept {
  if (!started_) {
    started_ = true;
    restart(t_ns);
  }
  const int64_t j = fit_.nearest_index(t_ns);
  const double r = static_cast<double>(t_ns) - fit_.deadline_of(j);
  if (fit_.locked && std::abs(r) > static_cast<double>(config_.gate_ns)) {
    ++outliers_;
    if (++consecutive_outliers_ >= config_.relock_after) {
      ++relocks_;
      restart(t_ns);
      idx_[0] = 0;
      t_[0] = t_ns;
      head_ = 1;
      count_ = 1;
      ++accepted_;
      return true;
    }
    return false;
  }
  consecutive_outliers_ = 0;
  // Two observations of one grid slot (a duplicate): keep the earlier, it has the smaller error.
  if (count_ > 0) {
    const std::size_t last = (head_ + config_.window - 1) % config_.window;
    if (idx_[last] == j) {
      if (t_ns < t_[last]) t_[last] = t_ns;
      return true;
    }
  }
  idx_[head_] = j;
  t_[head_] = t_ns;
  head_ = (head_ + 1) % config_.window;
  if (count_ < config_.window) ++count_;
  ++accepted_;
  ++since_fit_;
  if (count_ >= config_.min_samples && (!fit_.locked || since_fit_ >= config_.refit_every)) refit();
  return true;
}

void TickGridEstimator::refit() noexcept {
  since_fit_ = 0;
  const std::size_t n = count_;
  const std::size_t w = config_.window;
  const std::size_t first = (head_ + w - count_) % w;
  auto at = [&](std::size_t i) { return (first + i) % w; };

  // Period: median slope between observations half a window apart.
  const std::size_t h = n / 2;
  std::size_t m = 0;
  for (std::size_t i = 0; i + h < n; ++i) {
    const int64_t dj = idx_[at(i + h)] - idx_[at(i)];
    if (dj <= 0) continue;
    scratch_[m++] = static_cast<double>(t_[at(i + h)] - t_[at(i)]) / static_cast<double>(dj);
  }
  if (m == 0) return;
  std::nth_element(scratch_.begin(), scratch_.begin() + static_cast<std::ptrdiff_t>(m / 2),
                   scratch_.begin() + static_cast<std::ptrdiff_t>(m));
  const double period = scratch_[m / 2];
  const double nominal = static_cast<double>(config_.nominal_period_ns);
  if (!(period > 0.5 * nominal && period < 2.0 * nominal)) return;  // not a plausible grid

  // Phase: a low quantile of the residuals against the newest observation's slot.
  const std::size_t newest = at(n - 1);
  const int64_t j_ref = idx_[newest];
  const double t_ref = static_cast<double>(t_[newest]);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t k = at(i);
    scratch_[i] = static_cast<double>(t_[k]) - t_ref - static_cast<double>(idx_[k] - j_ref) * period;
  }
  const auto q = static_cast<std::size_t>(config_.phase_quantile * static_cast<double>(n - 1) + 0.5);
  std::nth_element(scratch_.begin(), scratch_.begin() + static_cast<std::ptrdiff_t>(q),
                   scratch_.begin() + static_cast<std::ptrdiff_t>(n));
  fit_.period_ns = period;
  fit_.anchor_index = j_ref;
  fit_.anchor_ns = t_ref + scratch_[q];
  fit_.locked = true;
  ++fits_;
}

}  // namespace kudaku::client
