// The world's exact state in the protocol: core::State <-> kudaku_WorldSnapshot (idl/kudaku.idl,
// docs/protocol.md, "WorldSnapshot"). Both directions are loops over the core's one field list
// (core::KUDAKU_STATE_FIELDS): a field added there is carried, checked and restored without a
// change here. The server encodes (its snapshot thread, never the tick); kudaku-sim --verify and
// kudaku-sim --from-snapshot decode what a file holds, which is hostile until checked: every
// refusal names the field, the element and the value.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/state.hpp"
#include "dds/kudaku_dds.hpp"

namespace kudaku::server {

/// The scene a snapshot belongs to (what SceneInfo says of its generation).
struct SnapshotScene {
  std::string path, yaml, server_version;
  std::vector<std::string> overrides;
  double dt = 0;
  std::uint32_t protocol_version = 0;
};

/// A decoded and checked snapshot.
struct WorldSnapshotData {
  std::uint32_t generation = 0;
  std::uint64_t tick = 0;
  std::uint64_t state_hash = 0;  ///< as recorded; equals state_hash(state) once decoded
  std::uint8_t reason = 0;       ///< kudaku_SNAPSHOT_*
  SnapshotScene scene;
  core::State state;
};

/// A snapshot that is not one this build can restore; what() names the field and value.
class SnapshotError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Fills `out` (a zero or previously encoded sample; its old contents are freed) with `state`,
/// its hash and `scene`. Allocates: never on the tick.
void encode_snapshot(const core::State& state, std::uint32_t generation, std::uint8_t reason,
                     const SnapshotScene& scene, dds::Sample<kudaku_WorldSnapshot>& out);

/// Checks and decodes a received or recorded snapshot: every field of the state list present,
/// in order, with its extent and kind; each field's count equal to its sequence's length and to
/// the other fields of its extent; doubles finite; flags 0 or 1; the tick field equal to the
/// snapshot's tick; the hash of the decoded state equal to the snapshot's state_hash (so a
/// damaged value is refused, not restored). Throws SnapshotError.
WorldSnapshotData decode_snapshot(const kudaku_WorldSnapshot& in);

/// CDR bytes of a recorded WorldSnapshot message -> decode_snapshot. Throws SnapshotError for
/// bytes that are not a WorldSnapshot too.
WorldSnapshotData decode_snapshot_cdr(std::span<const std::uint8_t> cdr);

/// Payload bytes of a snapshot of a scene of these sizes (the state alone; the scene's text comes
/// on top): docs/protocol.md gives it per mass and spring. `anchors`: Model::friction_anchor_count().
std::uint64_t snapshot_state_bytes(std::uint64_t masses, std::uint64_t springs, std::uint64_t tools,
                                   std::uint64_t anchors = 0);

}  // namespace kudaku::server
