#include "kudaku_client/surface.hpp"

namespace kudaku::client {

namespace {

bool read_triangle(const kudaku_SurfaceTriangle& in, uint32_t mass_count, SurfaceTri& out) {
  if (in.a >= mass_count || in.b >= mass_count || in.c >= mass_count) return false;
  if (in.a == in.b || in.b == in.c || in.a == in.c) return false;
  if (in.kind != kudaku_SURFACE_OUTSIDE && in.kind != kudaku_SURFACE_CRACK) return false;
  out.face = in.face;
  out.mass[0] = in.a;
  out.mass[1] = in.b;
  out.mass[2] = in.c;
  out.kind = in.kind;
  return true;
}

}  // namespace

void BodySurfaceMesh::clear() {
  tris_.clear();
  valid_ = false;
  generation_ = revision_ = 0;
  tick_ = 0;
}

BodySurfaceMesh::Result BodySurfaceMesh::apply(const kudaku_BodySurface& s, uint32_t mass_count) {
  const bool same_generation = valid_ && s.generation == generation_;
  // A change of a revision already applied is a repeat. A full sample replaces whatever is held
  // (a restarted server counts generations and revisions from 0 again) unless it is the same one.
  if (same_generation && (s.full ? s.revision == revision_ && s.tick == tick_ : s.revision <= revision_))
    return Result::kStale;
  auto invalid = [&] {
    ++rejected_;
    valid_ = false;
    tris_.clear();
    return Result::kInvalid;
  };
  if (s.full) {
    if (s.removed._length != 0 || s.added._length != s.triangle_count ||
        s.base_revision != s.revision)
      return invalid();
    scratch_.clear();
    scratch_.reserve(s.added._length);
    for (uint32_t i = 0; i < s.added._length; ++i) {
      SurfaceTri t;
      if (!read_triangle(s.added._buffer[i], mass_count, t)) return invalid();
      if (!scratch_.empty() && t.face <= scratch_.back().face) return invalid();
      scratch_.push_back(t);
    }
  } else {
    if (!same_generation) {  // nothing of its generation held: wait for a full one
      valid_ = false;
      tris_.clear();
      return Result::kWaiting;
    }
    // A change that does not follow: the held surface is an older one of this generation, still
    // a real surface; it stays until the next full one.
    if (s.base_revision != revision_) return Result::kGap;
    // Merge: the current list minus `removed`, plus `added` (all ascending by face).
    scratch_.clear();
    scratch_.reserve(tris_.size() + s.added._length);
    std::size_t i = 0;
    uint32_t r = 0, a = 0;
    SurfaceTri next;
    while (i < tris_.size() || a < s.added._length) {
      const bool have_add = a < s.added._length;
      if (have_add && !read_triangle(s.added._buffer[a], mass_count, next)) return invalid();
      if (i < tris_.size() && (!have_add || tris_[i].face <= next.face)) {
        const SurfaceTri& t = tris_[i++];
        if (r < s.removed._length && s.removed._buffer[r] == t.face) {
          ++r;
          continue;
        }
        if (have_add && t.face == next.face) return invalid();  // added but not removed
        scratch_.push_back(t);
      } else {
        if (!scratch_.empty() && next.face <= scratch_.back().face) return invalid();
        scratch_.push_back(next);
        ++a;
      }
    }
    if (r != s.removed._length || scratch_.size() != s.triangle_count) return invalid();
  }
  tris_.swap(scratch_);
  generation_ = s.generation;
  revision_ = s.revision;
  tick_ = s.tick;
  valid_ = true;
  return Result::kApplied;
}

}  // namespace kudaku::client
