#include "recorder/tick_gaps.hpp"

#include <algorithm>
#include <string>

namespace kudaku::recorder {

TickGaps::TickGaps(std::string_view topic)
    : input_(topic == kudaku_TOPIC_TOOL_INPUT), status_(topic == kudaku_TOPIC_SIM_STATUS) {}

std::uint64_t TickGaps::on_sample(std::span<const std::uint8_t> cdr) {
  std::uint32_t key = 0, generation = 0;
  std::uint64_t tick = 0;
  std::string error;
  if (input_) {
    if (!dds::decode(cdr, input_sample_, error)) return 0;
    key = input_sample_->tool_id;
    generation = input_sample_->generation;
    tick = input_sample_->tick;
  } else if (status_) {
    if (!dds::decode(cdr, status_sample_, error)) return 0;
    generation = status_sample_->generation;
    tick = status_sample_->tick;
  } else {
    return 0;
  }
  auto it = std::find_if(last_.begin(), last_.end(), [&](const Last& l) { return l.key == key; });
  if (it == last_.end()) {
    if (last_.size() >= kMaxInstances) return 0;  // a flood of ids: not tracked
    last_.push_back({key, generation, tick});
    return 0;
  }
  std::uint64_t missing = 0;
  if (it->generation == generation && tick > it->tick + 1) missing = tick - it->tick - 1;
  if (it->generation != generation || tick > it->tick) {
    it->generation = generation;
    it->tick = tick;
  }
  return missing;
}

}  // namespace kudaku::recorder
