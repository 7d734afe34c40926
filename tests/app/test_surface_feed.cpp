// The BodySurface feed (app/surface_feed.hpp) and a client's copy of it
// (kudaku_client/surface.hpp): what a viewer assembles from the samples is the core's surface
// (World::surface) after every break, a late joiner gets there from the writer's history, and
// malformed or out-of-order samples never produce a wrong surface.
#include <gtest/gtest.h>

#include <deque>
#include <set>
#include <vector>

#include "app/surface_feed.hpp"
#include "core/world.hpp"
#include "cut_box.hpp"
#include "dds/sample.hpp"
#include "kudaku_client/surface.hpp"

namespace kudaku {
namespace {

using client::BodySurfaceMesh;
using core::Index;
using server::SurfaceFeed;

// Two bodies, so the feed's per-body ranges and local indices are exercised: a box torn apart
// across x = 0 and a small box beside it.
core::SceneDesc two_boxes() {
  core::SceneDesc s;
  s.floor.enabled = false;
  core::BodyDesc a;
  a.name = "torn";
  a.shape = core::Shape::box_by_masses(6, 6, 4);
  s.bodies.push_back(a);
  core::BodyDesc b;
  b.name = "still";
  b.shape = core::Shape::box_by_masses(3, 3, 3);
  b.position_m = core::Vec3(0.3, 0, 0);
  s.bodies.push_back(b);
  return s;
}

std::vector<std::uint8_t> spring_state(const core::World& w) {
  std::vector<std::uint8_t> out(w.model().spring_count());
  for (Index k = 0; k < out.size(); ++k)
    out[k] = w.state().spring_connected[k] ? kudaku_SPRING_ELASTIC : kudaku_SPRING_BROKEN;
  return out;
}

// World::surface of body b in body-local masses, ascending by face (the feed's face ids are
// body-local too: compare masses only, in order).
std::vector<std::array<std::uint32_t, 3>> core_surface(const core::World& w, Index b) {
  const core::BodyInfo& info = w.model().bodies[b];
  std::vector<std::array<std::uint32_t, 3>> out;
  for (const core::SurfaceTriangle& t : w.surface()) {
    if (t.mass[0] < info.first_mass || t.mass[0] >= info.first_mass + info.mass_count) continue;
    out.push_back({static_cast<std::uint32_t>(t.mass[0] - info.first_mass),
                   static_cast<std::uint32_t>(t.mass[1] - info.first_mass),
                   static_cast<std::uint32_t>(t.mass[2] - info.first_mass)});
  }
  return out;
}

std::vector<std::array<std::uint32_t, 3>> mesh_surface(const BodySurfaceMesh& m) {
  std::vector<std::array<std::uint32_t, 3>> out;
  for (const auto& t : m.triangles()) out.push_back({t.mass[0], t.mass[1], t.mass[2]});
  return out;
}

struct Copy {
  dds::Sample<kudaku_BodySurface> s;
};

// Copies a sample (its sequences) so a test can keep a history of them.
void copy_sample(const kudaku_BodySurface& in, kudaku_BodySurface& out) {
  out.body_id = in.body_id;
  out.generation = in.generation;
  out.tick = in.tick;
  out.revision = in.revision;
  out.base_revision = in.base_revision;
  out.full = in.full;
  out.triangle_count = in.triangle_count;
  dds::resize(out.removed, in.removed._length);
  dds::resize(out.added, in.added._length);
  for (std::uint32_t i = 0; i < in.removed._length; ++i) out.removed._buffer[i] = in.removed._buffer[i];
  for (std::uint32_t i = 0; i < in.added._length; ++i) out.added._buffer[i] = in.added._buffer[i];
}

TEST(SurfaceFeed, AViewerAssemblesTheCoresSurfaceAfterEveryBreak) {
  core::World w(two_boxes());
  const core::BodyInfo torn = w.model().bodies[0];
  SurfaceFeed feed(w.model());
  BodySurfaceMesh mesh[2];
  std::deque<Copy> history[2];  // the writer's history: the last SURFACE_HISTORY_DEPTH samples
  dds::Sample<kudaku_BodySurface> sample;
  int fulls = 0, changes = 0;
  std::size_t largest_change = 0;
  auto publish = [&](std::uint64_t tick) {
    const std::vector<std::uint8_t> st = spring_state(w);
    for (Index b = 0; b < 2; ++b) {
      if (!feed.update(b, st)) continue;
      feed.fill(b, 7, tick, *sample);
      EXPECT_EQ(sample->body_id, b);
      EXPECT_EQ(sample->generation, 7u);
      EXPECT_EQ(sample->tick, tick);
      if (sample->full) {
        ++fulls;
      } else {
        ++changes;
        largest_change = std::max<std::size_t>(largest_change, sample->added._length);
        EXPECT_LT(sample->added._length, sample->triangle_count);
      }
      ASSERT_EQ(mesh[b].apply(*sample, w.model().bodies[b].mass_count),
                BodySurfaceMesh::Result::kApplied)
          << "body " << b << " revision " << sample->revision;
      history[b].emplace_back();
      copy_sample(*sample, *history[b].back().s);
      if (history[b].size() > kudaku_SURFACE_HISTORY_DEPTH) history[b].pop_front();
    }
  };
  publish(0);
  EXPECT_EQ(fulls, 2);  // revision 0 of each body
  for (Index b = 0; b < 2; ++b) {
    EXPECT_EQ(mesh_surface(mesh[b]), core_surface(w, b));
    for (const auto& t : mesh[b].triangles()) EXPECT_EQ(t.kind, kudaku_SURFACE_OUTSIDE);
  }
  const std::set<std::uint32_t> outside = [&] {
    std::set<std::uint32_t> f;
    for (const auto& t : mesh[0].triangles()) f.insert(t.face);
    return f;
  }();
  // Tear the first box apart across x = 0 and publish after every step, as the server's
  // publisher does at each BodyState hand-off.
  core::State s = w.state();
  for (Index i = torn.first_mass; i < torn.first_mass + torn.mass_count; ++i)
    s.velocity_m_per_s[i] = core::Vec3(s.position_m[i].x() > 0.0 ? 1.5 : -1.5, 0, 0);
  w.set_state(s);
  for (int k = 0; k < 600 && w.body_stats(0).largest_fragment_share > 0.8; ++k) {
    w.step();
    publish(w.state().tick);
    ASSERT_EQ(mesh_surface(mesh[0]), core_surface(w, 0)) << "tick " << w.state().tick;
  }
  ASSERT_LE(w.body_stats(0).largest_fragment_share, 0.8);
  EXPECT_GT(changes, 0);
  EXPECT_EQ(mesh[1].revision(), 0u);  // the still box never changed
  EXPECT_EQ(mesh_surface(mesh[1]), core_surface(w, 1));
  // The crack faces are exactly those the intact box did not have outside.
  std::size_t crack = 0;
  for (const auto& t : mesh[0].triangles()) {
    EXPECT_EQ(t.kind == kudaku_SURFACE_CRACK, outside.count(t.face) == 0) << "face " << t.face;
    crack += t.kind == kudaku_SURFACE_CRACK;
  }
  EXPECT_GT(crack, 0u);

  // A late joiner gets the writer's history: the last full sample is in it, and applying the
  // history in order gives the same surface.
  BodySurfaceMesh late;
  bool saw_full = false;
  for (const Copy& c : history[0]) {
    const auto r = late.apply(*c.s, torn.mass_count);
    saw_full = saw_full || c.s->full;
    if (saw_full) EXPECT_EQ(r, BodySurfaceMesh::Result::kApplied);
    else EXPECT_EQ(r, BodySurfaceMesh::Result::kWaiting);
  }
  EXPECT_TRUE(saw_full);
  EXPECT_EQ(mesh_surface(late), core_surface(w, 0));
  EXPECT_EQ(late.revision(), mesh[0].revision());
  // Repeated samples change nothing.
  EXPECT_EQ(late.apply(*history[0].back().s, torn.mass_count), BodySurfaceMesh::Result::kStale);
}

TEST(SurfaceFeed, AFailedWriteIsFollowedByAFullSurface) {
  core::World w(two_boxes());
  SurfaceFeed feed(w.model());
  dds::Sample<kudaku_BodySurface> sample;
  std::vector<std::uint8_t> st = spring_state(w);
  ASSERT_TRUE(feed.update(0, st));
  feed.fill(0, 1, 0, *sample);
  EXPECT_FALSE(feed.update(0, st));  // nothing changed: nothing due
  feed.lost(0);
  ASSERT_TRUE(feed.update(0, st));
  feed.fill(0, 1, 5, *sample);
  EXPECT_TRUE(sample->full);
  EXPECT_EQ(sample->revision, 1u);
}

// Many breaks at once (a cut across a whole box between two hand-offs): one change, applied.
TEST(SurfaceFeed, ACutInOneHandOffIsOneChange) {
  core::World w(test::free_box(7, 7, 5));
  SurfaceFeed feed(w.model());
  BodySurfaceMesh mesh;
  dds::Sample<kudaku_BodySurface> sample;
  const std::uint32_t n = w.model().bodies[0].mass_count;
  ASSERT_TRUE(feed.update(0, spring_state(w)));
  feed.fill(0, 0, 1, *sample);
  ASSERT_EQ(mesh.apply(*sample, n), BodySurfaceMesh::Result::kApplied);
  core::State s = w.state();
  const double zc = test::middle_height(s.position_m);
  test::springs_across(w.model(), s.position_m, zc, [&](Index k) { s.spring_connected[k] = 0; });
  w.set_state(s);
  ASSERT_TRUE(feed.update(0, spring_state(w)));
  feed.fill(0, 0, 2, *sample);
  EXPECT_EQ(sample->revision, 1u);
  ASSERT_EQ(mesh.apply(*sample, n), BodySurfaceMesh::Result::kApplied)
      << "full " << sample->full << " removed " << sample->removed._length << " added "
      << sample->added._length << " count " << sample->triangle_count;
  EXPECT_EQ(mesh_surface(mesh), core_surface(w, 0));
}

TEST(SurfaceMesh, RefusesWhatDoesNotFit) {
  core::World w(two_boxes());
  const std::uint32_t n = w.model().bodies[0].mass_count;
  SurfaceFeed feed(w.model());
  dds::Sample<kudaku_BodySurface> full;
  ASSERT_TRUE(feed.update(0, spring_state(w)));
  feed.fill(0, 3, 0, *full);
  ASSERT_GT(full->added._length, 4u);

  BodySurfaceMesh m;
  // A mass out of range: refused, and nothing is drawn until a good full sample.
  full->added._buffer[2].b = n;
  EXPECT_EQ(m.apply(*full, n), BodySurfaceMesh::Result::kInvalid);
  EXPECT_FALSE(m.valid());
  EXPECT_TRUE(m.triangles().empty());
  full->added._buffer[2].b = full->added._buffer[2].a == 0 ? 1 : 0;
  full->added._buffer[2].b = full->added._buffer[2].a;  // a degenerate triangle
  EXPECT_EQ(m.apply(*full, n), BodySurfaceMesh::Result::kInvalid);
  // Restore the triangle from a fresh feed.
  SurfaceFeed again(w.model());
  ASSERT_TRUE(again.update(0, spring_state(w)));
  again.fill(0, 3, 0, *full);
  // A count that does not add up.
  full->triangle_count += 1;
  EXPECT_EQ(m.apply(*full, n), BodySurfaceMesh::Result::kInvalid);
  full->triangle_count -= 1;
  // Faces out of order.
  std::swap(full->added._buffer[0], full->added._buffer[1]);
  EXPECT_EQ(m.apply(*full, n), BodySurfaceMesh::Result::kInvalid);
  std::swap(full->added._buffer[0], full->added._buffer[1]);
  ASSERT_EQ(m.apply(*full, n), BodySurfaceMesh::Result::kApplied);
  const std::size_t good = m.triangles().size();

  // A change that skips a revision: a gap; the surface stays the last good one.
  dds::Sample<kudaku_BodySurface> change;
  change->generation = 3;
  change->revision = 2;
  change->base_revision = 1;
  change->full = false;
  change->triangle_count = static_cast<std::uint32_t>(good);
  EXPECT_EQ(m.apply(*change, n), BodySurfaceMesh::Result::kGap);
  EXPECT_TRUE(m.valid());
  EXPECT_EQ(m.triangles().size(), good);
  // A change removing a face that is not there: refused.
  change->revision = 1;
  change->base_revision = 0;
  dds::resize(change->removed, 1);
  change->removed._buffer[0] = 1u << 30;
  change->triangle_count = static_cast<std::uint32_t>(good - 1);
  EXPECT_EQ(m.apply(*change, n), BodySurfaceMesh::Result::kInvalid);
  EXPECT_FALSE(m.valid());
  // A change of another generation with no full sample of it: waiting, nothing drawn.
  ASSERT_EQ(m.apply(*full, n), BodySurfaceMesh::Result::kApplied);
  change->generation = 4;
  EXPECT_EQ(m.apply(*change, n), BodySurfaceMesh::Result::kWaiting);
  EXPECT_TRUE(m.triangles().empty());
}

}  // namespace
}  // namespace kudaku
