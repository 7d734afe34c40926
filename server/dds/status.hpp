// Waiting for discovery and for status changes. These block: init phase, clients and tests only.
#pragma once

#include <dds/dds.h>

#include <cstdint>

namespace kudaku::dds {

enum class EndpointKind { kWriter, kReader };

/// Current number of matched remote endpoints (readers of a writer, writers of a reader).
/// Reading it clears the entity's "matched changed" flag. Throws DdsError.
uint32_t matched_count(dds_entity_t endpoint, EndpointKind kind);

/// Blocks until `endpoint` has at least `count` matched peers or `timeout` [ns] passes; returns
/// whether it got there. Waits on a waitset (no polling). Throws DdsError.
bool wait_for_matched(dds_entity_t endpoint, EndpointKind kind, uint32_t count,
                      dds_duration_t timeout);

/// Blocks until one of the statuses in `status_mask` (DDS_*_STATUS bits) is raised on `entity`
/// or `timeout` [ns] passes; returns whether one was. Does not clear it: reading the status
/// (e.g. dds_get_requested_deadline_missed_status) does. Throws DdsError.
bool wait_for_status(dds_entity_t entity, uint32_t status_mask, dds_duration_t timeout);

}  // namespace kudaku::dds
