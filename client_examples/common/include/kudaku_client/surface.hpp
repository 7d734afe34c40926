// A client's copy of one body's surface from kudaku/BodySurface (docs/protocol.md,
// "BodySurface"): full samples replace it, changes apply in revision order, and anything that
// does not fit (a gap, another generation's change, a triangle naming a mass out of range, a
// count that does not add up) leaves the surface waiting for the next full sample instead of
// drawing a wrong one.
#pragma once

#include "kudaku.h"

#include <cstdint>
#include <vector>

namespace kudaku::client {

struct SurfaceTri {
  uint32_t face = 0;
  uint32_t mass[3] = {0, 0, 0};  ///< counter-clockwise seen from outside
  uint8_t kind = kudaku_SURFACE_OUTSIDE;
};

class BodySurfaceMesh {
 public:
  enum class Result {
    kApplied,  ///< the surface is now at the sample's revision
    kStale,    ///< an older or repeated revision of the current generation: ignored
    kWaiting,  ///< a change while no surface of its generation is held (a late joiner's history
               ///< starts with the changes before its full sample): waiting for a full one
    kGap,      ///< a change that does not follow the revision held (one was lost): the held
               ///< surface stays until a full one
    kInvalid,  ///< malformed (an index out of range, unsorted faces, a wrong count): waiting
  };

  /// `mass_count`: the body's masses (BodyTopology.mass_count of the same generation).
  Result apply(const kudaku_BodySurface& s, uint32_t mass_count);
  void clear();

  /// Whether the triangles are a surface the server sent (a full one and changes that fit).
  bool valid() const { return valid_; }
  uint32_t generation() const { return generation_; }
  uint32_t revision() const { return revision_; }
  uint64_t tick() const { return tick_; }
  /// Ascending by face.
  const std::vector<SurfaceTri>& triangles() const { return tris_; }
  uint64_t rejected() const { return rejected_; }

 private:
  std::vector<SurfaceTri> tris_, scratch_;
  uint32_t generation_ = 0, revision_ = 0;
  uint64_t tick_ = 0;
  bool valid_ = false;
  uint64_t rejected_ = 0;
};

}  // namespace kudaku::client
