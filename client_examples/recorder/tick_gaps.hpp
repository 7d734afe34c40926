// kudaku-record's count of the ticks missing from the per-tick topics (docs/recording.md).
#pragma once

#include "dds/kudaku_dds.hpp"

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace kudaku::recorder {

// The ticks missing from a topic the server writes once per stepped tick and instance
// (ToolInput per tool, SimStatus): no DDS status counts a best-effort sample lost in transport,
// or one a reliable writer's history let go before a slow reader acknowledged it, but the gap
// in `tick` shows it. A new generation (reset, load) starts the count again; a tick at or
// before the last one seen (a replayed or duplicated sample) is not a gap.
class TickGaps {
 public:
  explicit TickGaps(std::string_view topic);
  /// Whether `topic` is one the server writes once per stepped tick (ToolInput, SimStatus).
  bool tracked() const noexcept { return input_ || status_; }

  /// The ticks missing before this sample (encapsulation header + CDR, as recorded): 0 if none,
  /// if it does not decode, or if the topic is not tracked. At most 256 instances are tracked.
  std::uint64_t on_sample(std::span<const std::uint8_t> cdr);

 private:
  static constexpr std::size_t kMaxInstances = 256;
  struct Last {
    std::uint32_t key, generation;
    std::uint64_t tick;
  };
  bool input_, status_;
  std::vector<Last> last_;
  dds::Sample<kudaku_ToolInput> input_sample_;
  dds::Sample<kudaku_SimStatus> status_sample_;
};

}  // namespace kudaku::recorder
