// Owning samples and sequence helpers for the generated C types.
//
// Memory rules of Cyclone 0.10's C mapping that the server relies on (docs/protocol.md,
// "Real-time use"):
// - A zero-initialised T is a valid empty sample: null sequences, null unbounded strings, and
//   bounded strings (string<N>) are inline char arrays.
// - Deserialising into an existing sample (what Reader does) reuses its sequence buffers when
//   they are large enough (_maximum >= length) and grows them with realloc otherwise; an
//   unbounded string is reused when the old text is at least as long. A sequence whose
//   _release is false is never grown: excess elements are silently dropped. reserve() below
//   sets _release, so reserved buffers grow if they must.
// - dds_sample_free(DDS_FREE_CONTENTS) frees what the sample points to, not the sample.
#pragma once

#include "dds/topic_traits.hpp"

#include <dds/dds.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <new>
#include <span>
#include <type_traits>
#include <utility>
#include <vector>

namespace kudaku::dds {

/// Frees what `sample` points to and leaves it zero (an empty, reusable sample).
template <TopicType T>
void free_contents(T& sample) noexcept {
  dds_sample_free(&sample, TopicTraits<T>::descriptor, DDS_FREE_CONTENTS);
  sample = T{};
}

/// Owns one sample of T: zero-initialised, its contents freed on destruction. Move-only; a
/// moved-from Sample is empty. Use it for anything Reader::take_latest fills, since a sample
/// with sequences or strings then owns heap buffers.
template <TopicType T>
class Sample {
 public:
  Sample() noexcept : value_{} {}
  ~Sample() { free_contents(value_); }

  Sample(const Sample&) = delete;
  Sample& operator=(const Sample&) = delete;
  Sample(Sample&& other) noexcept : value_(std::exchange(other.value_, T{})) {}
  Sample& operator=(Sample&& other) noexcept {
    if (this != &other) {
      free_contents(value_);
      value_ = std::exchange(other.value_, T{});
    }
    return *this;
  }

  T& get() noexcept { return value_; }
  const T& get() const noexcept { return value_; }
  T& operator*() noexcept { return value_; }
  const T& operator*() const noexcept { return value_; }
  T* operator->() noexcept { return &value_; }
  const T* operator->() const noexcept { return &value_; }

 private:
  T value_;
};

/// A fixed array of owned samples (what a Reader takes into). Move-only.
template <TopicType T>
class SampleArray {
 public:
  explicit SampleArray(std::size_t n) : samples_(n) {}  // value-initialised: all zero
  ~SampleArray() { clear(); }

  SampleArray(const SampleArray&) = delete;
  SampleArray& operator=(const SampleArray&) = delete;
  SampleArray(SampleArray&& other) noexcept : samples_(std::move(other.samples_)) {
    other.samples_.clear();
  }
  SampleArray& operator=(SampleArray&& other) noexcept {
    if (this != &other) {
      clear();
      samples_ = std::move(other.samples_);
      other.samples_.clear();
    }
    return *this;
  }

  T& operator[](std::size_t i) noexcept { return samples_[i]; }
  const T& operator[](std::size_t i) const noexcept { return samples_[i]; }
  std::size_t size() const noexcept { return samples_.size(); }
  T* data() noexcept { return samples_.data(); }

 private:
  void clear() noexcept {
    for (T& s : samples_) free_contents(s);
    samples_.clear();
  }

  std::vector<T> samples_;
};

/// The element type of a generated sequence struct (dds_sequence_xxx).
template <typename Seq>
using SequenceElement = std::remove_pointer_t<decltype(Seq::_buffer)>;

/// Gives `seq` room for `n` elements (new elements zeroed), owned by the sample (_release =
/// true). Allocates: init phase, or wherever a growing scene is loaded. Throws std::bad_alloc.
/// Only for sequences of plain elements (numbers, Point3f, SpringPair), which is all the
/// contract has.
template <typename Seq>
void reserve(Seq& seq, uint32_t n) {
  using E = SequenceElement<Seq>;
  static_assert(std::is_trivially_copyable_v<E>, "reserve() is for sequences of plain elements");
  if (seq._maximum >= n) return;
  void* grown = dds_realloc(seq._buffer, sizeof(E) * n);
  if (grown == nullptr) throw std::bad_alloc();
  std::memset(static_cast<E*>(grown) + seq._maximum, 0, sizeof(E) * (n - seq._maximum));
  seq._buffer = static_cast<E*>(grown);
  seq._maximum = n;
  seq._release = true;
}

/// Sets the length of `seq` to `n`, growing it first if needed (which allocates).
template <typename Seq>
void resize(Seq& seq, uint32_t n) {
  reserve(seq, n);
  seq._length = n;
}

/// The elements of `seq` as a span (no copy).
template <typename Seq>
std::span<SequenceElement<Seq>> elements(Seq& seq) noexcept {
  return {seq._buffer, seq._length};
}
template <typename Seq>
std::span<const SequenceElement<Seq>> elements(const Seq& seq) noexcept {
  return {seq._buffer, seq._length};
}

}  // namespace kudaku::dds
