// The server's intake of kudaku/ToolCommand: what reaches the tick, and what never does.
//
// - A content filter on reception (dds::Topic::set_filter) drops a command whose tool_id is not
//   a tool of the running scene, and one from a writer other than the tool's owner, before it
//   enters the reader's history: a flood of unknown ids or of a second writer never displaces
//   the owner's commands and never creates instances. Both are counted (per tool for the
//   foreign ones).
// - The reader has resource limits (instances, samples per instance); what they refuse is
//   counted by Cyclone's sample-rejected status.
// - take() serves the known tools first (a read per tool instance), then reads the rest (a
//   first sample of a tool, notices that a writer went away) in one bounded pass. It only ever
//   reads: a read copies the samples out and marks them read, and never frees anything in
//   Cyclone (dds_rhc_default.c, read_w_qminv_inst), whereas a take in the tick returned the
//   received sample's buffer to Cyclone's serdata freelist from the tick's thread, which mallocs
//   a magazine when the thread's is full (q_freelist.c, nn_freelist_push), and freed the
//   instance of a writer that left (free_empty_instance). release_read(), off the tick, takes
//   what the tick has read of instances that are no longer alive, so they never pile up.
// Everything is allocated in the constructor; set_tools, set_owner and take never allocate,
// free, block or throw (the filter's table is atomics, shared with Cyclone's receive thread).
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "dds/kudaku_dds.hpp"

namespace kudaku::server {

class CommandIntake {
 public:
  /// The most tools a scene may have (dds.max_tools is at most this).
  static constexpr std::size_t kMaxTools = 256;

  struct Entry {
    std::uint32_t slot = 0;                 ///< index given to set_tools
    const kudaku_ToolCommand* command = nullptr;  ///< nullptr: `writer` went away (notice)
    std::uint64_t writer = 0;               ///< publication handle of the writer
  };

  struct Counters {
    std::uint64_t unknown_tool = 0;      ///< dropped at reception: not a tool of the scene
    std::uint64_t samples_rejected = 0;  ///< refused by the reader's resource limits
    std::uint64_t take_overflow = 0;     ///< a take filled its buffer (the rest waits a tick)
    std::uint64_t take_failures = 0;
  };

  /// `max_tools` bounds the tools of a scene; `deadline` is the command deadline QoS. Creates
  /// its own topic entity on `participant` (the filter belongs to it). Throws DdsError.
  CommandIntake(const dds::Participant& participant, std::size_t max_tools, dds_duration_t deadline);
  ~CommandIntake();
  CommandIntake(const CommandIntake&) = delete;
  CommandIntake& operator=(const CommandIntake&) = delete;

  /// The tools of the scene, slot i for tool id ids[i] (ids.size() <= max_tools). Owners reset.
  void set_tools(std::span<const std::uint32_t> ids) noexcept;
  /// The owner (publication handle; 0: free) the filter lets through for slot `slot`.
  void set_owner(std::uint32_t slot, std::uint64_t owner) noexcept;

  /// What arrived since the last call (known tools first), read, not taken: each sample is
  /// returned once (it is marked read). The entries are valid until the next take. For the tick.
  std::span<const Entry> take() noexcept;

  /// Off the tick (the publisher's thread, every round): takes the samples take() has already
  /// read from instances that are no longer alive (their writers left or disposed them), so that
  /// their buffers and the instances are freed on this thread, never the tick's. An alive
  /// instance keeps its one read sample, which the next command replaces (on Cyclone's receive
  /// thread). Returns the samples taken; never throws. Not concurrent with itself.
  std::size_t release_read() noexcept;
  /// Samples release_read() took so far.
  std::uint64_t released() const noexcept { return released_.load(std::memory_order_relaxed); }

  /// Commands for tool ids that are not tools of the scene, dropped at reception.
  std::uint64_t unknown_dropped() const noexcept {
    return table_->unknown.load(std::memory_order_relaxed);
  }
  /// Commands of writers that did not own tool `slot`, dropped at reception.
  std::uint64_t foreign_dropped(std::uint32_t slot) const noexcept;
  /// The counters so far. Reads (and resets) Cyclone's sample-rejected status: call from one
  /// thread only (the publisher); the others are atomics the tick updates.
  Counters counters() noexcept;
  std::size_t max_tools() const noexcept { return max_tools_; }
  dds_entity_t reader() const noexcept { return reader_.get(); }

  /// The filter (public for the DDS callback only).
  static bool filter(const void* sample, const dds_sample_info_t* info, void* arg);

 private:
  struct alignas(64) Slot {
    std::atomic<std::uint32_t> tool_id{UINT32_MAX};  // UINT32_MAX: unused
    std::atomic<std::uint64_t> owner{0};
    std::atomic<std::uint64_t> foreign{0};
    dds_instance_handle_t instance = 0;  // tick only
  };
  struct Table {
    std::array<Slot, kMaxTools> slots;
    std::atomic<std::uint32_t> count{0};
    std::atomic<std::uint64_t> unknown{0};
  };

  std::int32_t slot_of(std::uint32_t tool_id) const noexcept;
  void collect(dds_return_t n) noexcept;

  std::size_t max_tools_;
  std::size_t capacity_;  // samples per take
  std::unique_ptr<Table> table_;
  dds::Topic<kudaku_ToolCommand> topic_;
  dds::Entity reader_;
  std::vector<kudaku_ToolCommand> samples_;
  std::vector<void*> ptrs_;
  std::vector<dds_sample_info_t> infos_;
  std::vector<kudaku_ToolCommand> kept_;  // entries point here
  std::vector<Entry> entries_;
  std::size_t entry_count_ = 0;
  // release_read()'s own buffers (its thread's, never the tick's).
  std::vector<kudaku_ToolCommand> release_samples_;
  std::vector<void*> release_ptrs_;
  std::vector<dds_sample_info_t> release_infos_;
  std::atomic<std::uint64_t> take_overflow_{0}, take_failures_{0}, released_{0};
  std::uint64_t samples_rejected_ = 0;  // counters() only
};

}  // namespace kudaku::server
