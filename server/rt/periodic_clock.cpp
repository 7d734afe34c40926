#include "rt/periodic_clock.hpp"

#include <cerrno>
#include <ctime>

namespace kudaku::rt {

namespace {
constexpr std::int64_t kNsPerS = 1'000'000'000;
}

std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

void sleep_until_ns(std::int64_t deadline_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(deadline_ns % kNsPerS);
  // clock_nanosleep returns the error instead of setting errno; EINTR: a signal, sleep on to the
  // same absolute deadline.
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

std::int64_t next_slot(std::int64_t t0_ns, std::int64_t period_ns, std::int64_t slot,
                       std::int64_t now_ns) noexcept {
  const std::int64_t next = slot + 1;
  if (t0_ns + next * period_ns > now_ns) return next;
  // The first slot strictly in the future.
  return (now_ns - t0_ns) / period_ns + 1;
}

void PeriodicClock::start(std::int64_t t0_ns) noexcept {
  t0_ns_ = t0_ns;
  slot_ = 0;
  started_slot_ = false;
  overruns_ = 0;
  skipped_ = 0;
}

PeriodicClock::Wake PeriodicClock::wait() noexcept {
  if (started_slot_) {
    // The previous slot's work is done now: decide where the schedule goes.
    const std::int64_t now = monotonic_ns();
    const std::int64_t next = next_slot(t0_ns_, period_ns_, slot_, now);
    if (next != slot_ + 1) {
      ++overruns_;
      skipped_ += static_cast<std::uint64_t>(next - slot_ - 1);
    }
    slot_ = next;
  }
  const std::int64_t deadline = t0_ns_ + slot_ * period_ns_;
  sleep_until_ns(deadline);
  const std::int64_t woke = monotonic_ns();
  started_slot_ = true;
  return Wake{slot_, deadline, woke - deadline};
}

}  // namespace kudaku::rt
