// The device's side of tool ownership (docs/safety.md, "What a device client must do"): the
// server names the writer that owns a tool in ToolFeedback.owner (its DDS GUID), and a device
// renders force only from feedback addressed to its own ToolCommand writer.
#pragma once

#include <array>
#include <cstdint>

#include "dds/kudaku_dds.hpp"

namespace kudaku::client {

using Guid = std::array<std::uint8_t, 16>;

/// The GUID of a DDS entity (the device's ToolCommand writer). Throws dds::DdsError.
Guid guid_of(dds_entity_t entity);

/// Whether `fb` is addressed to the writer `writer_guid`: the server drives the tool with that
/// writer's commands. An all-zero owner (no owner) is never anyone's.
bool owns(const kudaku_ToolFeedback& fb, const Guid& writer_guid) noexcept;

/// The force the device must render from `fb` [N]: fb.force when it owns the tool, else zero.
std::array<double, 3> force_to_render(const kudaku_ToolFeedback& fb, const Guid& writer_guid) noexcept;

}  // namespace kudaku::client
