// Reader<T>: takes samples of one kudaku topic into preallocated buffers.
#pragma once

#include "dds/entity.hpp"
#include "dds/error.hpp"
#include "dds/qos.hpp"
#include "dds/sample.hpp"
#include "dds/status.hpp"
#include "dds/topic.hpp"

#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

namespace kudaku::dds {

/// A data reader of topic T with `capacity` preallocated samples (twice: one set to take into,
/// one holding the newest sample per instance). Construction may throw DdsError (init phase);
/// the take calls are noexcept, never block, and take into the preallocated samples, so with
/// fixed-size types they do not touch the heap (tests/dds/test_hot_path.cpp counts it).
/// Sequence-bearing types allocate only while a sequence grows past what its buffer held; taking
/// a sample too large for Cyclone's pool frees Cyclone's serialised copy of it (one free()).
///
/// "Newest" is the order Cyclone delivers an instance's samples in (reception order); with the
/// keep-last-1 presets there is at most one per instance anyway.
///
/// Not thread-safe: one thread takes (the tick, or a client's receive loop).
template <TopicType T>
class Reader {
 public:
  static constexpr std::size_t kDefaultCapacity = 16;

  /// `capacity` bounds the instances (keys) one take can return: make it at least the number of
  /// tools (ToolCommand) or bodies (BodyState) that can be live at once.
  explicit Reader(const Topic<T>& topic, std::size_t capacity = kDefaultCapacity)
      : Reader(topic, preset_qos(TopicTraits<T>::preset), capacity) {}

  Reader(const Topic<T>& topic, const Qos& qos, std::size_t capacity = kDefaultCapacity)
      : capacity_(capacity == 0 ? 1 : capacity),
        reader_(check_entity(dds_create_reader(topic.participant(), topic.handle(), qos.get(),
                                               nullptr),
                             "dds_create_reader", TopicTraits<T>::name)),
        // ANY_STATE: wake for every sample, including dispose/unregister notifications, which
        // the takes below then consume so the condition does not stay triggered.
        readcond_(check_entity(dds_create_readcondition(reader_.get(), DDS_ANY_STATE),
                               "dds_create_readcondition", TopicTraits<T>::name)),
        waitset_(check_entity(dds_create_waitset(topic.participant()), "dds_create_waitset",
                              TopicTraits<T>::name)),
        scratch_(capacity_),
        latest_(capacity_),
        scratch_ptrs_(capacity_),
        scratch_info_(capacity_),
        latest_info_(capacity_) {
    check(dds_waitset_attach(waitset_.get(), readcond_.get(), 0), "dds_waitset_attach",
          TopicTraits<T>::name);
    for (std::size_t i = 0; i < capacity_; ++i) scratch_ptrs_[i] = &scratch_[i];
  }

  /// Takes everything available and moves the newest valid sample (across all instances: the
  /// latest source timestamp) into `out`. Returns 1 if `out` now holds a new sample, 0 if there
  /// was none (out untouched), or a negative DDS_RETCODE_*.
  ///
  /// `out` swaps buffers with the reader's sample, so with sequence-bearing types it must be a
  /// sample the caller owns (Sample<T>, or freed with free_contents()). Clears latest().
  dds_return_t take_latest(T& out) noexcept {
    const dds_return_t n = take_into_latest();
    if (n <= 0) return n;
    std::size_t newest = 0;
    for (std::size_t i = 1; i < latest_count_; ++i)
      if (latest_info_[i].source_timestamp > latest_info_[newest].source_timestamp) newest = i;
    std::swap(out, latest_[newest]);
    latest_count_ = 0;
    return 1;
  }

  /// Takes everything available and keeps the newest valid sample of each instance. Returns the
  /// number of instances with new data (then in latest()), or a negative DDS_RETCODE_*.
  dds_return_t take_latest_per_key() noexcept { return take_into_latest(); }

  /// The samples of the last take_latest_per_key(), one per instance, in first-seen order. Valid
  /// until the next take on this reader. Mutable so a caller may swap a sample's buffers out.
  std::span<T> latest() noexcept { return {latest_.data(), latest_count_}; }
  std::span<const dds_sample_info_t> latest_info() const noexcept {
    return {latest_info_.data(), latest_count_};
  }

  /// Samples dropped because more instances had data than `capacity` allows (since creation).
  uint64_t dropped_instances() const noexcept { return dropped_instances_; }

  /// Blocks up to `timeout` [ns] until data (or an instance state change) is available. Returns
  /// > 0 when there is, 0 on timeout, or a negative DDS_RETCODE_*. For clients; never the tick.
  dds_return_t wait(dds_duration_t timeout) noexcept {
    return dds_waitset_wait(waitset_.get(), nullptr, 0, timeout);
  }

  /// Copies and resets the requested-deadline-missed status (total_count: instances that had
  /// no sample within the requested deadline, counted once per missed period).
  dds_return_t requested_deadline_missed(dds_requested_deadline_missed_status_t& out) noexcept {
    return dds_get_requested_deadline_missed_status(reader_.get(), &out);
  }

  /// Writers currently matched. Throws DdsError.
  uint32_t matched_writers() const { return matched_count(reader_.get(), EndpointKind::kReader); }

  /// Blocks until `count` writers match or `timeout` [ns] passes. Throws DdsError.
  bool wait_for_writers(uint32_t count, dds_duration_t timeout) const {
    return wait_for_matched(reader_.get(), EndpointKind::kReader, count, timeout);
  }

  std::size_t capacity() const noexcept { return capacity_; }
  dds_entity_t handle() const noexcept { return reader_.get(); }

 private:
  // A bound on takes per call: with keep-last-1 one take drains the reader whenever capacity
  // covers the instances; a deeper history may need more, but the tick's cost stays bounded.
  static constexpr int kMaxTakesPerCall = 4;

  dds_return_t take_into_latest() noexcept {
    latest_count_ = 0;
    const auto cap = static_cast<uint32_t>(capacity_);
    for (int pass = 0; pass < kMaxTakesPerCall; ++pass) {
      // Non-null buffer pointers: Cyclone deserialises into our samples instead of lending its
      // own, so nothing is allocated here and there is no loan to return.
      const dds_return_t n = dds_take(reader_.get(), scratch_ptrs_.data(), scratch_info_.data(),
                                      capacity_, cap);
      if (n < 0) return n;
      for (dds_return_t i = 0; i < n; ++i) keep_if_newest(static_cast<std::size_t>(i));
      if (static_cast<uint32_t>(n) < cap) break;
    }
    return static_cast<dds_return_t>(latest_count_);
  }

  void keep_if_newest(std::size_t i) noexcept {
    const dds_sample_info_t& info = scratch_info_[i];
    if (!info.valid_data) return;  // dispose/unregister notice: key only, no data
    std::size_t slot = 0;
    while (slot < latest_count_ && latest_info_[slot].instance_handle != info.instance_handle)
      ++slot;
    if (slot == latest_count_) {
      if (latest_count_ == capacity_) {
        ++dropped_instances_;
        return;
      }
      ++latest_count_;
    }
    // Swap, not copy: sequence buffers change owner instead of being duplicated, and the
    // scratch sample gets the older buffers to deserialise into next time.
    std::swap(latest_[slot], scratch_[i]);
    latest_info_[slot] = info;
  }

  std::size_t capacity_;
  Entity reader_;
  Entity readcond_;
  Entity waitset_;
  SampleArray<T> scratch_;
  SampleArray<T> latest_;
  std::vector<void*> scratch_ptrs_;
  std::vector<dds_sample_info_t> scratch_info_;
  std::vector<dds_sample_info_t> latest_info_;
  std::size_t latest_count_ = 0;
  uint64_t dropped_instances_ = 0;
};

}  // namespace kudaku::dds
