// A single-slot hand-off of the newest value from one producer to one consumer (a triple
// buffer): wait-free on both sides, no allocation after construction, no lock.
//
// The real-time tick fills back() and publish()es it; the consumer (a thread that writes the
// tick's outputs to DDS) take()s the newest one. A value published before the consumer took the
// previous one replaces it: publish() says so (the caller counts it). The consumer never sees a
// torn value and never waits for the producer, and the producer never waits for the consumer.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

namespace kudaku::rt {

template <typename T>
class LatestSlot {
 public:
  LatestSlot() = default;
  LatestSlot(const LatestSlot&) = delete;
  LatestSlot& operator=(const LatestSlot&) = delete;

  /// Producer only: the buffer to fill (its earlier contents are an older value: overwrite it).
  T& back() noexcept { return buffers_[back_]; }

  /// Producer only: makes back() the newest value. True when the value published before it was
  /// never taken (it is replaced, lost to the consumer).
  bool publish() noexcept {
    const std::uint8_t prev = middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh),
                                               std::memory_order_acq_rel);
    back_ = prev & kIndex;
    return (prev & kFresh) != 0;
  }

  /// Consumer only: the newest value if one was published since the last take, else nullptr.
  /// Valid until the next take().
  T* take() noexcept {
    if ((middle_.load(std::memory_order_acquire) & kFresh) == 0) return nullptr;
    const std::uint8_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = prev & kIndex;
    return &buffers_[front_];
  }

  /// Any thread: whether a published value waits to be taken.
  bool pending() const noexcept { return (middle_.load(std::memory_order_acquire) & kFresh) != 0; }

 private:
  static constexpr std::uint8_t kIndex = 3;
  static constexpr std::uint8_t kFresh = 4;
  std::array<T, 3> buffers_{};
  std::uint8_t back_ = 0;                  // producer's
  std::atomic<std::uint8_t> middle_{1};    // shared: index | kFresh
  std::uint8_t front_ = 2;                 // consumer's
};

}  // namespace kudaku::rt
