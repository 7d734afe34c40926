#include "kudaku_client/clock.hpp"

#include <cerrno>
#include <ctime>
#include <stdexcept>

namespace kudaku::client {

int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * kNsPerSec + ts.tv_nsec;
}

void sleep_until_ns(int64_t deadline_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / kNsPerSec);
  ts.tv_nsec = static_cast<long>(deadline_ns % kNsPerSec);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

PeriodicSchedule::PeriodicSchedule(int64_t start_ns, int64_t period_ns)
    : start_ns_(start_ns), period_ns_(period_ns) {
  if (period_ns <= 0) throw std::invalid_argument("PeriodicSchedule: period must be > 0 ns");
}

int64_t PeriodicSchedule::advance(int64_t now_ns) noexcept {
  ++next_index_;
  const int64_t deadline = next_deadline_ns();
  if (now_ns >= deadline) {
    // Late by one period or more: resume at the first deadline after now, count the rest.
    const int64_t behind = (now_ns - deadline) / period_ns_ + 1;
    next_index_ += behind;
    skipped_ += static_cast<uint64_t>(behind);
  }
  return next_deadline_ns();
}

int64_t PeriodicSchedule::wait() noexcept {
  const int64_t deadline = next_deadline_ns();
  sleep_until_ns(deadline);
  const int64_t now = monotonic_ns();
  advance(now);
  return now > deadline ? now - deadline : 0;
}

}  // namespace kudaku::client
