#include "app/surface_feed.hpp"

#include <algorithm>
#include <stdexcept>

#include "dds/sample.hpp"

namespace kudaku::server {

SurfaceFeed::SurfaceFeed(const core::Model& model) : model_(model) {
  const core::Model& m = model;
  bodies_.resize(m.bodies.size());
  // A body's cells and faces are contiguous (compiled body after body, core/surface.cpp): find
  // each body's ranges from the masses of its cells' springs and of its faces.
  core::Index c = 0, f = 0;
  for (std::size_t b = 0; b < m.bodies.size(); ++b) {
    Body& body = bodies_[b];
    const core::BodyInfo& info = m.bodies[b];
    body.first_mass = info.first_mass;
    body.mass_count = info.mass_count;
    body.first_spring = info.first_spring;
    body.spring_count = info.spring_count;
    const core::Index mass_end = info.first_mass + info.mass_count;
    body.first_cell = c;
    while (c < m.cell_count() && m.cell_edge[m.cell_edge_offset[c]] >= info.first_spring &&
           m.cell_edge[m.cell_edge_offset[c]] < info.first_spring + info.spring_count)
      ++c;
    body.cell_end = c;
    body.first_face = f;
    while (f < m.face_count() && m.face_mass[f][0] >= info.first_mass && m.face_mass[f][0] < mass_end)
      ++f;
    body.face_end = f;
    body.material.assign(body.cell_end - body.first_cell, 0);
    // The intact body's outside: every spring connected.
    rebuild(body, {}, false);
    body.outside.assign(body.face_end - body.first_face, 0);
    for (const FeedTriangle& t : body.current) body.outside[t.face] = 1;
    for (FeedTriangle& t : body.current) t.kind = kudaku_SURFACE_OUTSIDE;
    body.current.clear();
  }
  if (c != m.cell_count() || f != m.face_count())
    throw std::logic_error("SurfaceFeed: the model's cells or faces are not grouped by body");
}

void SurfaceFeed::rebuild(Body& body, std::span<const std::uint8_t> spring_state, bool use_state) {
  const core::Model& m = model_;
  for (core::Index c = body.first_cell; c < body.cell_end; ++c) {
    bool all = true;
    for (core::Index e = m.cell_edge_offset[c]; e < m.cell_edge_offset[c + 1] && all; ++e)
      all = !use_state || spring_state[m.cell_edge[e]] != kudaku_SPRING_BROKEN;
    body.material[c - body.first_cell] = all ? 1 : 0;
  }
  auto material = [&](core::Index c) {
    return c != core::Model::kNoCell && c >= body.first_cell && c < body.cell_end &&
           body.material[c - body.first_cell] != 0;
  };
  body.current.clear();
  for (core::Index f = body.first_face; f < body.face_end; ++f) {
    const bool m0 = material(m.face_cell[f][0]), m1 = material(m.face_cell[f][1]);
    if (m0 == m1) continue;
    const std::array<core::Index, 3>& t = m.face_mass[f];
    FeedTriangle tri;
    tri.face = static_cast<std::uint32_t>(f - body.first_face);
    // Stored order faces away from face_cell[f][0]: outward when that side is the material.
    const core::Index o[3] = {t[0], m0 ? t[1] : t[2], m0 ? t[2] : t[1]};
    for (int k = 0; k < 3; ++k) tri.mass[k] = static_cast<std::uint32_t>(o[k] - body.first_mass);
    tri.kind = !body.outside.empty() && body.outside[tri.face] ? kudaku_SURFACE_OUTSIDE
                                                               : kudaku_SURFACE_CRACK;
    body.current.push_back(tri);
  }
}

bool SurfaceFeed::update(core::Index b, std::span<const std::uint8_t> spring_state) {
  Body& body = bodies_[b];
  std::int64_t broken = 0;
  for (core::Index s = body.first_spring; s < body.first_spring + body.spring_count; ++s)
    broken += spring_state[s] == kudaku_SPRING_BROKEN;
  if (body.started && broken == body.broken && !body.force_full) return false;
  body.broken = broken;
  std::swap(body.previous, body.current);
  rebuild(body, spring_state, true);
  body.due = !body.started || body.force_full || body.current != body.previous;
  if (!body.due) std::swap(body.previous, body.current);  // keep `previous` as the last written
  return body.due;
}

void SurfaceFeed::fill(core::Index b, std::uint32_t generation, std::uint64_t tick,
                       kudaku_BodySurface& out) {
  Body& body = bodies_[b];
  const std::vector<FeedTriangle>& cur = body.current;
  const std::vector<FeedTriangle>& prev = body.previous;
  const std::uint32_t base = body.revision;
  const std::uint32_t revision = body.started ? base + 1 : 0;
  out.body_id = static_cast<std::uint32_t>(b);
  out.generation = generation;
  out.tick = tick;
  out.revision = revision;
  out.triangle_count = static_cast<std::uint32_t>(cur.size());
  // The change: a merge of the two lists, both ascending by face.
  std::size_t removed = 0, added = 0;
  auto diff = [&](auto&& on_removed, auto&& on_added) {
    std::size_t i = 0, j = 0;
    while (i < prev.size() || j < cur.size()) {
      if (j == cur.size() || (i < prev.size() && prev[i].face < cur[j].face)) {
        on_removed(prev[i++]);
      } else if (i == prev.size() || cur[j].face < prev[i].face) {
        on_added(cur[j++]);
      } else {
        if (!(prev[i] == cur[j])) {
          on_removed(prev[i]);
          on_added(cur[j]);
        }
        ++i;
        ++j;
      }
    }
  };
  bool full = !body.started || body.force_full || revision % kudaku_SURFACE_FULL_EVERY == 0;
  if (!full) {
    diff([&](const FeedTriangle&) { ++removed; }, [&](const FeedTriangle&) { ++added; });
    // A removed face id costs 4 bytes, an added triangle 20 (17 aligned): no smaller, send all.
    full = removed * 4 + added * 20 >= cur.size() * 20;
  }
  auto put = [&](std::uint32_t at, const FeedTriangle& t) {
    out.added._buffer[at] = {t.face, t.mass[0], t.mass[1], t.mass[2], t.kind};
  };
  if (full) {
    out.full = true;
    out.base_revision = revision;
    dds::resize(out.removed, 0);
    dds::resize(out.added, static_cast<std::uint32_t>(cur.size()));
    for (std::size_t k = 0; k < cur.size(); ++k) put(static_cast<std::uint32_t>(k), cur[k]);
  } else {
    out.full = false;
    out.base_revision = base;
    dds::resize(out.removed, static_cast<std::uint32_t>(removed));
    dds::resize(out.added, static_cast<std::uint32_t>(added));
    std::uint32_t r = 0, a = 0;
    diff([&](const FeedTriangle& t) { out.removed._buffer[r++] = t.face; },
         [&](const FeedTriangle& t) { put(a++, t); });
  }
  body.revision = revision;
  body.started = true;
  body.due = false;
  body.force_full = false;
}

}  // namespace kudaku::server
