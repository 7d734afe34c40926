// The tick-grid estimator: learns the server's tick grid (deadlines phase + j * period on the
// shared CLOCK_MONOTONIC) from noisy observations of its deadlines, so a client can send each
// command to arrive just before the server's next tick. kudaku_client/phase_lock.hpp builds the
// device's phase lock on it; use that unless you need the grid alone.
//
// An observation is a time that is a server deadline plus a small, mostly positive error: the
// client computes it from ToolFeedback / SimStatus as
//   server_time_ns - wake_lateness_ns - step_compute_ns
// (what is left is the tick's take, force shaping and write time, a few microseconds, plus the
// rare preemption between the step and the write: the outliers). Observations need not come from
// consecutive ticks: each is placed on the grid by rounding against the current fit, so lost
// samples and slots the server skipped after an overrun cost nothing.
//
// The fit runs over a sliding window of accepted observations (preallocated; add() never
// allocates):
// - period: the median of the slopes between observations half a window apart (Theil-Sen), which
//   ignores outliers and follows a drifting period (a different clock or a configured period
//   that is not the nominal one) at the rate the window slides;
// - phase: a low quantile of the residuals against that period (the errors are one-sided, so
//   the lower quantile is close to the true deadline).
// Once locked, an observation whose residual exceeds the gate is an outlier and not used; a run
// of outliers means the grid moved (a restarted server): the estimator drops its fit and locks
// again from the newer observations.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace kudaku::client {

struct TickGridConfig {
  int64_t nominal_period_ns = 1'000'000;  ///< the period assumed until the first fit
  std::size_t window = 2048;              ///< observations in the fit (sliding window)
  std::size_t min_samples = 64;           ///< observations before the first fit
  std::size_t refit_every = 32;           ///< accepted observations between fits
  double phase_quantile = 0.1;            ///< quantile of the residuals taken as the phase
  int64_t gate_ns = 150'000;              ///< |residual| above this is an outlier once locked
  std::size_t relock_after = 64;          ///< consecutive outliers that drop the fit
};

/// A snapshot of the fit: deadline(j) = anchor_ns + (j - anchor_index) * period_ns.
struct GridFit {
  bool locked = false;
  double period_ns = 0;
  double anchor_ns = 0;       ///< a fitted deadline
  int64_t anchor_index = 0;   ///< its grid index

  /// The first fitted deadline strictly after `t_ns` (needs period_ns > 0).
  int64_t next_deadline_after(int64_t t_ns) const noexcept;
  /// The last fitted deadline at or before `t_ns`.
  int64_t deadline_at_or_before(int64_t t_ns) const noexcept;
  /// The grid index nearest to `t_ns`.
  int64_t nearest_index(int64_t t_ns) const noexcept;
  double deadline_of(int64_t index) const noexcept {
    return anchor_ns + static_cast<double>(index - anchor_index) * period_ns;
  }
};

class TickGridEstimator {
 public:
  explicit TickGridEstimator(const TickGridConfig& config = {});

  /// One observation of a deadline [ns] (plus its error). Returns false for an outlier.
  bool add(int64_t t_ns) noexcept;

  const GridFit& fit() const noexcept { return fit_; }
  bool locked() const noexcept { return fit_.locked; }
  const TickGridConfig& config() const noexcept { return config_; }

  /// Residual [ns] of `t_ns` against the current grid (observation minus nearest deadline).
  double residual(int64_t t_ns) const noexcept;

  uint64_t accepted() const noexcept { return accepted_; }
  uint64_t outliers() const noexcept { return outliers_; }
  uint64_t fits() const noexcept { return fits_; }
  /// Times the fit was dropped after relock_after consecutive outliers.
  uint64_t relocks() const noexcept { return relocks_; }

 private:
  void restart(int64_t t_ns) noexcept;
  void refit() noexcept;

  TickGridConfig config_;
  GridFit fit_;
  // Ring buffer of accepted observations: grid index and time.
  std::vector<int64_t> idx_;
  std::vector<int64_t> t_;
  std::size_t head_ = 0;   // next slot to write
  std::size_t count_ = 0;  // valid entries
  std::vector<double> scratch_;
  std::size_t since_fit_ = 0;
  std::size_t consecutive_outliers_ = 0;
  bool started_ = false;
  uint64_t accepted_ = 0, outliers_ = 0, fits_ = 0, relocks_ = 0;
};

}  // namespace kudaku::client
