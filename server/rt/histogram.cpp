#include "rt/histogram.hpp"

#include <bit>
#include <cmath>

namespace kudaku::rt {

int Histogram::bucket_of(std::int64_t v) noexcept {
  if (v < 0) v = 0;
  const auto u = static_cast<std::uint64_t>(v);
  if (u < 2 * kSub) return static_cast<int>(u);  // exact: 0..63
  int e = 63 - std::countl_zero(u);                // 2^e <= u < 2^(e+1), e >= kSubBits + 1
  if (e > kMaxExponent) return kBuckets - 1;
  const int sub = static_cast<int>((u >> (e - kSubBits)) & (kSub - 1));
  return (e - kSubBits + 1) * kSub + sub;
}

std::int64_t Histogram::bucket_upper(int b) noexcept {
  if (b < 2 * kSub) return b;
  const int e = b / kSub + kSubBits - 1;
  const int sub = b % kSub;
  const std::uint64_t lo = (std::uint64_t{1} << e) + (static_cast<std::uint64_t>(sub) << (e - kSubBits));
  return static_cast<std::int64_t>(lo + (std::uint64_t{1} << (e - kSubBits)) - 1);
}

void Histogram::record(std::int64_t v) noexcept {
  if (v < 0) v = 0;
  // Single writer: load + store is enough, and cheaper than a locked read-modify-write.
  auto& b = buckets_[static_cast<std::size_t>(bucket_of(v))];
  b.store(b.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  count_.store(count_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  sum_.store(sum_.load(std::memory_order_relaxed) + v, std::memory_order_relaxed);
  if (v > max_.load(std::memory_order_relaxed)) max_.store(v, std::memory_order_relaxed);
}

void Histogram::reset() noexcept {
  for (auto& b : buckets_) b.store(0, std::memory_order_relaxed);
  count_.store(0, std::memory_order_relaxed);
  max_.store(0, std::memory_order_relaxed);
  sum_.store(0, std::memory_order_relaxed);
}

double Histogram::mean() const noexcept {
  const std::uint64_t n = count();
  return n == 0 ? 0.0 : static_cast<double>(sum_.load(std::memory_order_relaxed)) / static_cast<double>(n);
}

std::int64_t Histogram::percentile(double q) const noexcept {
  const std::uint64_t n = count();
  if (n == 0) return 0;
  if (q < 0) q = 0;
  if (q > 1) q = 1;
  auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(n)));
  if (rank == 0) rank = 1;
  std::uint64_t seen = 0;
  const std::int64_t mx = max();
  for (int b = 0; b < kBuckets; ++b) {
    seen += buckets_[static_cast<std::size_t>(b)].load(std::memory_order_relaxed);
    if (seen >= rank) {
      const std::int64_t up = bucket_upper(b);
      return up < mx ? up : mx;
    }
  }
  return mx;  // a concurrent writer made count run ahead of the buckets
}

}  // namespace kudaku::rt
