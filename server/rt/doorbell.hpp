// A wake-up from a real-time thread to a waiting thread, on a Linux futex.
//
// ring() never blocks and never allocates: an atomic increment and, only when the other thread
// is asleep, one FUTEX_WAKE system call (which returns at once). wait() sleeps until a ring()
// after the ticket was read, or the timeout. The pattern (no wake-up can be lost):
//
//   consumer: for (;;) { t = bell.ticket(); if (work()) continue; bell.wait(t, timeout); }
//   producer: publish the work; bell.ring();
#pragma once

#include <linux/futex.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>

namespace kudaku::rt {

class Doorbell {
 public:
  Doorbell() = default;
  Doorbell(const Doorbell&) = delete;
  Doorbell& operator=(const Doorbell&) = delete;

  /// The waiter: read before looking for work.
  std::uint32_t ticket() const noexcept { return seq_.load(std::memory_order_seq_cst); }

  /// The waiter: sleeps unless the bell rang since `ticket` was read, at most `timeout_ns`.
  void wait(std::uint32_t ticket, std::int64_t timeout_ns) noexcept {
    sleeping_.store(1, std::memory_order_seq_cst);
    if (seq_.load(std::memory_order_seq_cst) == ticket) {
      timespec ts{static_cast<time_t>(timeout_ns / 1'000'000'000),
                  static_cast<long>(timeout_ns % 1'000'000'000)};
      (void)syscall(SYS_futex, word(), FUTEX_WAIT_PRIVATE, ticket, &ts, nullptr, 0);
    }
    sleeping_.store(0, std::memory_order_relaxed);
  }

  /// Any thread (the tick): wakes the waiter. Never blocks.
  void ring() noexcept {
    seq_.fetch_add(1, std::memory_order_seq_cst);
    if (sleeping_.load(std::memory_order_seq_cst) != 0)
      (void)syscall(SYS_futex, word(), FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr, 0);
  }

 private:
  static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t) &&
                std::atomic<std::uint32_t>::is_always_lock_free);
  std::uint32_t* word() noexcept { return reinterpret_cast<std::uint32_t*>(&seq_); }
  std::atomic<std::uint32_t> seq_{0};
  std::atomic<std::uint32_t> sleeping_{0};
};

}  // namespace kudaku::rt
