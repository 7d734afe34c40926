// A bounded first-in first-out hand-off from one producer to one consumer: N slots (a power of
// two) and one spare buffer of the producer's, wait-free on both sides, no lock, no allocation
// after construction (every slot is zeroed, so its pages are touched, when the ring is built).
//
// The real-time tick fills back() and publish()es it; the consumer (the thread that writes the
// tick's outputs to DDS) reads front() and pop()s it, in the order they were published. While
// the consumer is behind by fewer than N values nothing is lost. When all N slots wait to be
// read, back() is the spare buffer: publish() then drops it (the newest value) and says so, so
// the caller counts it. Neither side ever waits for the other.
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace kudaku::rt {

template <typename T, std::size_t N>
class SpscRing {
  static_assert(N >= 2 && (N & (N - 1)) == 0, "N must be a power of two, at least 2");

 public:
  SpscRing() = default;
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  static constexpr std::size_t capacity() noexcept { return N; }

  /// Producer only: the buffer to fill for the next publish(). Chosen on the first call after the
  /// previous publish() and the same until the next one (a slot the consumer frees meanwhile does
  /// not change it): a free ring slot if there is one, else the spare buffer. Its earlier
  /// contents are an older value: overwrite them.
  T& back() noexcept {
    if (latched_ == nullptr) {
      const std::uint64_t tail = tail_.load(std::memory_order_acquire);  // the consumer is done with it
      if (head_local_ - tail < N) {
        latched_ = &slots_[head_local_ & (N - 1)];
        latched_spare_ = false;
      } else {
        latched_ = &spare_;
        latched_spare_ = true;
      }
    }
    return *latched_;
  }

  /// Producer only: queues back() for the consumer. True when back() was the spare buffer (the
  /// ring was full): the value is dropped, the consumer never sees it.
  bool publish() noexcept {
    back();
    latched_ = nullptr;
    if (latched_spare_) return true;
    ++head_local_;
    head_.store(head_local_, std::memory_order_release);
    return false;
  }

  /// Consumer only: the oldest queued value, nullptr when none. Valid until pop().
  T* front() noexcept {
    if (head_.load(std::memory_order_acquire) == tail_local_) return nullptr;
    return &slots_[tail_local_ & (N - 1)];
  }

  /// Consumer only: releases front()'s slot to the producer. Only after front() returned a value.
  void pop() noexcept {
    ++tail_local_;
    tail_.store(tail_local_, std::memory_order_release);
  }

  /// Any thread: how many values wait to be read (a snapshot).
  std::size_t size() const noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_acquire);
    return static_cast<std::size_t>(head_.load(std::memory_order_acquire) - tail);
  }

 private:
  std::array<T, N> slots_{};
  T spare_{};
  // Producer's.
  alignas(64) std::atomic<std::uint64_t> head_{0};  // values published (written by the producer)
  std::uint64_t head_local_ = 0;
  T* latched_ = nullptr;
  bool latched_spare_ = false;
  // Consumer's.
  alignas(64) std::atomic<std::uint64_t> tail_{0};  // values popped (written by the consumer)
  std::uint64_t tail_local_ = 0;
};

}  // namespace kudaku::rt
