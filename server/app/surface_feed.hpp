// The BodySurface feed (docs/protocol.md, "BodySurface"): each body's surface rebuilt from a
// BodyState hand-off's spring states, off the tick, and written as a full list or as the change
// from the last revision. The surface is a function of which springs are connected (the faces
// of the lattice's cells with material on one side only, core/surface.cpp), so the publisher
// derives it from the snapshot it already has: the tick does no work for it.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "core/model.hpp"
#include "kudaku.h"

namespace kudaku::server {

/// One triangle as the wire carries it: body-local face id and masses, and its SURFACE_* kind.
struct FeedTriangle {
  std::uint32_t face = 0;
  std::uint32_t mass[3] = {0, 0, 0};
  std::uint8_t kind = kudaku_SURFACE_OUTSIDE;
  bool operator==(const FeedTriangle&) const = default;
};

class SurfaceFeed {
 public:
  /// Allocates (per body its cells, faces and the intact body's outside); never on the tick.
  explicit SurfaceFeed(const core::Model& model);

  core::Index body_count() const { return static_cast<core::Index>(bodies_.size()); }

  /// Rebuilds body b's surface from `spring_state` (SPRING_* of every spring of the scene, as in
  /// the BodyState hand-off: SPRING_BROKEN is disconnected) when its broken springs changed
  /// since the last call, or on the first call. Returns whether a sample is due (the first
  /// call, or the surface changed); then fill() writes it.
  bool update(core::Index b, std::span<const std::uint8_t> spring_state);

  /// Writes body b's due sample into `out` (its sequences grown as needed): a full surface at
  /// revision 0 and every kudaku_SURFACE_FULL_EVERY revisions (or when the change would not be
  /// smaller), else the change from the previous revision.
  void fill(core::Index b, std::uint32_t generation, std::uint64_t tick, kudaku_BodySurface& out);

  /// The sample fill() wrote for body b was not delivered (a failed write): the next update
  /// writes a full surface, so readers waiting after the gap recover at once.
  void lost(core::Index b) { bodies_[b].force_full = true; }

  /// Body b's surface as last updated, ascending by face.
  const std::vector<FeedTriangle>& surface(core::Index b) const { return bodies_[b].current; }
  std::uint32_t revision(core::Index b) const { return bodies_[b].revision; }

 private:
  struct Body {
    core::Index first_mass = 0, mass_count = 0, first_spring = 0, spring_count = 0;
    core::Index first_cell = 0, cell_end = 0, first_face = 0, face_end = 0;
    std::vector<std::uint8_t> outside;  ///< per face of the body: on the intact body's outside
    std::vector<std::uint8_t> material; ///< per cell of the body (scratch of update)
    std::vector<FeedTriangle> current, previous;
    std::int64_t broken = -1;           ///< broken springs at the last update (-1: none yet)
    std::uint32_t revision = 0;
    bool started = false;               ///< a sample was written (revision counts from it)
    bool due = false;
    bool force_full = false;
  };
  void rebuild(Body& body, std::span<const std::uint8_t> connected_of_spring, bool use_state);

  const core::Model& model_;
  std::vector<Body> bodies_;
};

}  // namespace kudaku::server
