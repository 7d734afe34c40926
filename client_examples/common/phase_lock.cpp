#include "kudaku_client/phase_lock.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace kudaku::client {

namespace {
constexpr auto kRelaxed = std::memory_order_relaxed;
}  // namespace

PhaseLockConfig PhaseLockConfig::fixed(int64_t lead_ns, int64_t period_ns) {
  PhaseLockConfig c;
  c.period_ns = period_ns;
  c.lead.initial_ns = lead_ns;
  c.lead.min_ns = lead_ns;
  c.lead.max_ns = lead_ns;
  c.lead.probe_ns = 0;
  c.lead.step_ns = 0;
  return c;
}

// ---- FitCell --------------------------------------------------------------------------------

void PhaseLock::FitCell::store(const GridFit& f) noexcept {
  const uint32_t v = version_.load(kRelaxed);
  version_.store(v + 1, kRelaxed);
  std::atomic_thread_fence(std::memory_order_release);
  locked_.store(f.locked, kRelaxed);
  period_.store(f.period_ns, kRelaxed);
  anchor_.store(f.anchor_ns, kRelaxed);
  index_.store(f.anchor_index, kRelaxed);
  version_.store(v + 2, std::memory_order_release);
}

bool PhaseLock::FitCell::load(GridFit& out) const noexcept {
  for (int attempt = 0; attempt < 4; ++attempt) {
    const uint32_t v1 = version_.load(std::memory_order_acquire);
    if (v1 & 1u) continue;
    GridFit f;
    f.locked = locked_.load(kRelaxed);
    f.period_ns = period_.load(kRelaxed);
    f.anchor_ns = anchor_.load(kRelaxed);
    f.anchor_index = index_.load(kRelaxed);
    std::atomic_thread_fence(std::memory_order_acquire);
    if (version_.load(kRelaxed) == v1) {
      out = f;
      return true;
    }
  }
  return false;
}

// ---- PhaseLock ------------------------------------------------------------------------------

namespace {
PhaseLockConfig normalised(PhaseLockConfig c) {
  c.period_ns = std::max<int64_t>(c.period_ns, 1);
  c.grid.nominal_period_ns = c.period_ns;
  if (c.lead.miss_cost_ns <= 0) c.lead.miss_cost_ns = c.period_ns;
  return c;
}
}  // namespace

PhaseLock::PhaseLock(const PhaseLockConfig& config)
    : config_(normalised(config)),
      grid_(config_.grid),
      lead_(config_.lead),
      lead_ns_(lead_.lead_ns()),
      lead_min_(lead_.lead_ns()),
      lead_max_(lead_.lead_ns()) {
  config_.lead = lead_.config();  // as clamped
  feedback_fit_.period_ns = device_fit_.period_ns = static_cast<double>(config_.period_ns);
  fit_cell_.store(feedback_fit_);  // not locked, the nominal period
  period_.store(static_cast<double>(config_.period_ns), kRelaxed);
}

bool PhaseLock::locked() const noexcept { return locked_.load(std::memory_order_acquire); }

GridFit PhaseLock::fit() const noexcept {
  // The calling thread's last good snapshot of this lock's fit, for when a write is in progress.
  thread_local const PhaseLock* owner = nullptr;
  thread_local GridFit last;
  if (owner != this) {
    owner = this;
    last = GridFit{};
    last.period_ns = static_cast<double>(config_.period_ns);
  }
  (void)fit_cell_.load(last);
  return last;
}

PhaseLock::Observation PhaseLock::on_status(const kudaku_SimStatus& s) noexcept {
  Observation o;
  if (s.run_state != kudaku_RUN_STATE_RUNNING && s.run_state != kudaku_RUN_STATE_PAUSED) return o;
  // The tick's feedback was written before its status, closer to the deadline: use its time
  // when this thread has seen it.
  int64_t written = s.server_time_ns;
  const FeedbackTime& ft = fb_times_[s.tick % kFeedbackTimes];
  if (ft.tick.load(std::memory_order_acquire) == s.tick) {
    const int64_t t = ft.time.load(kRelaxed);
    if (ft.tick.load(std::memory_order_acquire) == s.tick) written = std::min(written, t);
  }
  o.used = true;
  o.deadline_ns = written - s.wake_lateness_ns - s.step_compute_ns;
  o.inlier = grid_.add(o.deadline_ns);
  o.residual_ns = grid_.residual(o.deadline_ns);
  if (grid_.fits() != published_fits_ || grid_.locked() != published_locked_) {
    published_fits_ = grid_.fits();
    published_locked_ = grid_.locked();
    fit_cell_.store(grid_.fit());
    locked_.store(grid_.locked(), std::memory_order_release);
    period_.store(grid_.fit().period_ns, kRelaxed);
  }
  outliers_.store(grid_.outliers(), kRelaxed);
  relocks_.store(grid_.relocks(), kRelaxed);
  return o;
}

int PhaseLock::on_feedback(const kudaku_ToolFeedback& fb) noexcept {
  FeedbackTime& ft = fb_times_[fb.tick % kFeedbackTimes];
  ft.tick.store(~uint64_t{0}, kRelaxed);
  ft.time.store(fb.server_time_ns, kRelaxed);
  ft.tick.store(fb.tick, std::memory_order_release);

  (void)fit_cell_.load(feedback_fit_);  // else the previous snapshot
  if (!feedback_fit_.locked) return 0;
  // The tick that wrote this sample was due at the last deadline at or before its write.
  const int64_t due = feedback_fit_.deadline_at_or_before(fb.server_time_ns);
  const int64_t j = feedback_fit_.nearest_index(due);
  Planned& p = planned_[static_cast<std::size_t>(static_cast<uint64_t>(j) % kPlanned)];
  const uint64_t seq = p.seq.load(std::memory_order_acquire);
  if (seq == 0) return 0;
  const int64_t deadline = p.deadline.load(kRelaxed);
  const int arm = p.arm.load(kRelaxed);
  std::atomic_thread_fence(std::memory_order_acquire);
  if (p.seq.load(kRelaxed) != seq) return 0;  // rewritten meanwhile
  if (std::llabs(deadline - due) > config_.period_ns / 4) return 0;  // planned for another tick
  uint64_t expected = seq;
  if (!p.seq.compare_exchange_strong(expected, 0, std::memory_order_acq_rel)) return 0;  // judged
  const bool made = fb.applied_seq >= seq;
  lead_.record(arm, made);
  (made ? made_ : missed_).fetch_add(1, kRelaxed);
  below_bulk_.store(lead_.below_bulk(), kRelaxed);
  const int64_t lead = lead_.lead_ns();
  lead_ns_.store(lead, kRelaxed);
  note_lead(lead);
  return made ? 1 : -1;
}

void PhaseLock::note_lead(int64_t lead) noexcept {
  int64_t lo = lead_min_.load(kRelaxed);
  while (lead < lo && !lead_min_.compare_exchange_weak(lo, lead, kRelaxed)) {}
  int64_t hi = lead_max_.load(kRelaxed);
  while (lead > hi && !lead_max_.compare_exchange_weak(hi, lead, kRelaxed)) {}
}

PhaseLock::Slot PhaseLock::plan(uint64_t seq, int64_t now_ns) noexcept {
  Slot s;
  (void)fit_cell_.load(device_fit_);  // else the previous snapshot
  if (!device_fit_.locked) {
    s.deadline_ns = s.send_at_ns = now_ns;
    return s;
  }
  const GridFit& f = device_fit_;
  const int64_t P = config_.period_ns;
  s.arm = lead_.arm_of(seq);
  const int64_t centre = lead_ns_.load(kRelaxed);
  s.lead_ns = std::max<int64_t>(centre + s.arm * config_.lead.probe_ns, 0);
  int64_t deadline = f.next_deadline_after(now_ns + s.lead_ns);
  // One command per tick: never aim at the tick of the previous plan (or an earlier one).
  if (last_deadline_ != 0 && deadline <= last_deadline_ + P / 2)
    deadline = f.next_deadline_after(last_deadline_ + P / 2);
  if (last_deadline_ != 0) {
    const int64_t gap = std::llround(static_cast<double>(deadline - last_deadline_) / f.period_ns);
    if (gap > 1) s.skipped = static_cast<uint64_t>(gap - 1);
  }
  last_deadline_ = deadline;
  s.deadline_ns = deadline;
  s.send_at_ns = deadline - s.lead_ns;

  const int64_t j = f.nearest_index(deadline);
  Planned& p = planned_[static_cast<std::size_t>(static_cast<uint64_t>(j) % kPlanned)];
  p.seq.store(0, kRelaxed);
  std::atomic_thread_fence(std::memory_order_release);
  p.deadline.store(deadline, kRelaxed);
  p.arm.store(s.arm, kRelaxed);
  p.seq.store(seq, std::memory_order_release);
  planned_count_.fetch_add(1, kRelaxed);
  return s;
}

PhaseLock::Stats PhaseLock::stats() const noexcept {
  Stats st;
  st.planned = planned_count_.load(kRelaxed);
  st.made = made_.load(kRelaxed);
  st.missed = missed_.load(kRelaxed);
  st.below_bulk = below_bulk_.load(kRelaxed) - below_bulk_base_.load(kRelaxed);
  st.lead_min_ns = lead_min_.load(kRelaxed);
  st.lead_max_ns = lead_max_.load(kRelaxed);
  st.grid_outliers = outliers_.load(kRelaxed);
  st.grid_relocks = relocks_.load(kRelaxed);
  st.period_ns = period_.load(kRelaxed);
  return st;
}

void PhaseLock::reset_stats() noexcept {
  planned_count_.store(0, kRelaxed);
  made_.store(0, kRelaxed);
  missed_.store(0, kRelaxed);
  below_bulk_base_.store(below_bulk_.load(kRelaxed), kRelaxed);
  const int64_t lead = lead_ns_.load(kRelaxed);
  lead_min_.store(lead, kRelaxed);
  lead_max_.store(lead, kRelaxed);
}

}  // namespace kudaku::client
