#include "app/command_intake.hpp"

#include <algorithm>

namespace kudaku::server {

namespace {

// Instances the reader may hold: every tool, plus room for the instances that dispose notices of
// unknown ids create (they carry no data, so the filter does not see them).
std::int32_t max_instances_for(std::size_t max_tools) {
  return static_cast<std::int32_t>(std::max<std::size_t>(4 * max_tools, 16));
}

}  // namespace

bool CommandIntake::filter(const void* sample, const dds_sample_info_t* info, void* arg) {
  auto* table = static_cast<Table*>(arg);
  const auto* c = static_cast<const kudaku_ToolCommand*>(sample);
  const std::uint32_t n = table->count.load(std::memory_order_acquire);
  for (std::uint32_t i = 0; i < n; ++i) {
    Slot& s = table->slots[i];
    if (s.tool_id.load(std::memory_order_relaxed) != c->tool_id) continue;
    const std::uint64_t owner = s.owner.load(std::memory_order_relaxed);
    if (owner != 0 && owner != info->publication_handle) {
      s.foreign.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    return true;
  }
  table->unknown.fetch_add(1, std::memory_order_relaxed);
  return false;
}

CommandIntake::CommandIntake(const dds::Participant& participant, std::size_t max_tools,
                             dds_duration_t deadline)
    : max_tools_(std::clamp<std::size_t>(max_tools, 1, kMaxTools)),
      capacity_(std::max<std::size_t>(4 * max_tools_, 16)),
      table_(std::make_unique<Table>()),
      topic_(participant),
      samples_(capacity_),
      ptrs_(capacity_),
      infos_(capacity_),
      kept_(capacity_ + 1),
      entries_(capacity_ + 1),
      release_samples_(capacity_),
      release_ptrs_(capacity_),
      release_infos_(capacity_) {
  topic_.set_filter(&CommandIntake::filter, table_.get());
  const std::int32_t instances = max_instances_for(max_tools_);
  const dds::Qos qos = dds::Qos(dds::preset_qos(dds::QosPreset::kCommand))
                           .deadline(deadline)
                           .resource_limits(instances, instances, 1);
  reader_ = dds::Entity(dds::check_entity(
      dds_create_reader(participant.handle(), topic_.handle(), qos.get(), nullptr),
      "dds_create_reader", kudaku_TOPIC_TOOL_COMMAND));
  for (std::size_t i = 0; i < capacity_; ++i) ptrs_[i] = &samples_[i];
  for (std::size_t i = 0; i < capacity_; ++i) release_ptrs_[i] = &release_samples_[i];
  // Warm-up: the first read's lazy allocations (Cyclone's state of the calling thread) happen
  // here, not on a tick.
  (void)take();
}

CommandIntake::~CommandIntake() { reader_.reset(); }

void CommandIntake::set_tools(std::span<const std::uint32_t> ids) noexcept {
  const std::size_t n = std::min(ids.size(), max_tools_);
  table_->count.store(0, std::memory_order_release);
  for (std::size_t i = 0; i < kMaxTools; ++i) {
    Slot& s = table_->slots[i];
    s.tool_id.store(i < n ? ids[i] : UINT32_MAX, std::memory_order_relaxed);
    s.owner.store(0, std::memory_order_relaxed);
    s.instance = 0;
  }
  table_->count.store(static_cast<std::uint32_t>(n), std::memory_order_release);
}

void CommandIntake::set_owner(std::uint32_t slot, std::uint64_t owner) noexcept {
  if (slot < max_tools_) table_->slots[slot].owner.store(owner, std::memory_order_relaxed);
}

std::uint64_t CommandIntake::foreign_dropped(std::uint32_t slot) const noexcept {
  return slot < max_tools_ ? table_->slots[slot].foreign.load(std::memory_order_relaxed) : 0;
}

CommandIntake::Counters CommandIntake::counters() noexcept {
  dds_sample_rejected_status_t st{};
  if (dds_get_sample_rejected_status(reader_.get(), &st) == DDS_RETCODE_OK)
    samples_rejected_ += st.total_count_change;  // the status resets on every read
  Counters c;
  c.unknown_tool = table_->unknown.load(std::memory_order_relaxed);
  c.samples_rejected = samples_rejected_;
  c.take_overflow = take_overflow_.load(std::memory_order_relaxed);
  c.take_failures = take_failures_.load(std::memory_order_relaxed);
  return c;
}

std::int32_t CommandIntake::slot_of(std::uint32_t tool_id) const noexcept {
  const std::uint32_t n = table_->count.load(std::memory_order_relaxed);
  for (std::uint32_t i = 0; i < n; ++i)
    if (table_->slots[i].tool_id.load(std::memory_order_relaxed) == tool_id)
      return static_cast<std::int32_t>(i);
  return -1;
}

void CommandIntake::collect(dds_return_t n) noexcept {
  for (dds_return_t i = 0; i < n; ++i) {
    const dds_sample_info_t& info = infos_[static_cast<std::size_t>(i)];
    const kudaku_ToolCommand& c = samples_[static_cast<std::size_t>(i)];
    // An invalid sample (dispose, unregister) carries the key: the writer left the tool.
    const std::int32_t slot = slot_of(c.tool_id);
    if (slot < 0 || entry_count_ >= entries_.size()) continue;
    Entry& e = entries_[entry_count_];
    e.slot = static_cast<std::uint32_t>(slot);
    e.writer = info.publication_handle;
    if (info.valid_data) {
      table_->slots[static_cast<std::size_t>(slot)].instance = info.instance_handle;
      kept_[entry_count_] = c;
      e.command = &kept_[entry_count_];
    } else if (info.instance_state != DDS_IST_ALIVE) {
      e.command = nullptr;
    } else {
      continue;
    }
    ++entry_count_;
  }
}

std::span<const CommandIntake::Entry> CommandIntake::take() noexcept {
  entry_count_ = 0;
  const auto cap = static_cast<std::uint32_t>(capacity_);
  constexpr std::uint32_t kUnread =
      DDS_NOT_READ_SAMPLE_STATE | DDS_ANY_VIEW_STATE | DDS_ANY_INSTANCE_STATE;
  // Known tools first, each from its own instance: nothing else can crowd them out. Read, not
  // take (here and below): the tick never hands a buffer or an instance back to Cyclone. A read
  // sample stays in the reader until the next command of its instance replaces it (freed on
  // Cyclone's receive thread) or release_read() takes it (its instance no longer alive).
  const std::uint32_t tools = table_->count.load(std::memory_order_relaxed);
  for (std::uint32_t s = 0; s < tools; ++s) {
    Slot& slot = table_->slots[s];
    if (slot.instance == 0) continue;
    const dds_return_t n = dds_read_instance_mask(reader_.get(), ptrs_.data(), infos_.data(),
                                                  capacity_, cap, slot.instance, kUnread);
    if (n < 0) {
      slot.instance = 0;  // the instance is gone (its writers left); found again by the read below
      continue;
    }
    collect(n);
  }
  // Then one bounded pass over everything else not yet read: a tool's first sample, notices that
  // writers went away, a command that arrived after its instance's read above.
  const dds_return_t n =
      dds_read_mask(reader_.get(), ptrs_.data(), infos_.data(), capacity_, cap, kUnread);
  if (n < 0) {
    take_failures_.fetch_add(1, std::memory_order_relaxed);
  } else {
    if (static_cast<std::uint32_t>(n) == cap) take_overflow_.fetch_add(1, std::memory_order_relaxed);
    collect(n);
  }
  return {entries_.data(), entry_count_};
}

std::size_t CommandIntake::release_read() noexcept {
  // Only what the tick has read (it is done with those), and only of instances that are no
  // longer alive: a writer that left or disposed (a tool's owner gone, a hostile participant's
  // notices for unknown ids). Taking the last of them drops the instance.
  constexpr std::uint32_t kReadNotAlive = DDS_READ_SAMPLE_STATE | DDS_ANY_VIEW_STATE |
                                          DDS_NOT_ALIVE_DISPOSED_INSTANCE_STATE |
                                          DDS_NOT_ALIVE_NO_WRITERS_INSTANCE_STATE;
  const auto cap = static_cast<std::uint32_t>(capacity_);
  std::size_t total = 0;
  for (;;) {
    const dds_return_t n = dds_take_mask(reader_.get(), release_ptrs_.data(), release_infos_.data(),
                                         capacity_, cap, kReadNotAlive);
    if (n <= 0) break;
    total += static_cast<std::size_t>(n);
    if (static_cast<std::uint32_t>(n) < cap) break;
  }
  if (total != 0) released_.fetch_add(total, std::memory_order_relaxed);
  return total;
}

}  // namespace kudaku::server
