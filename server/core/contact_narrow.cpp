// The narrow phase (docs/model.md, "Contact"): the listed mass-mass pairs closer than d_c at the
// current positions, both masses still on a surface (a listed mass may have become debris since),
// sorted by (distance, a, b). The sort orders the pairs completely, so the
// result does not depend on the list's order (or on when the list was built).
#include <algorithm>

#include "core/phases.hpp"

namespace kudaku::core {

namespace {
// Above this many listed pairs the narrow phase is split among the threads (below, a fork-join
// costs more than it saves; the result is the same either way).
constexpr std::size_t kParallelPairs = 2048;
}  // namespace

void contact_narrow(StepContext& c) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  w.pair_count = 0;
  const ContactList& L = w.live();
  if (!m.contact_enabled || L.list_count == 0) return;
  // A mass passing exactly through a face's centroid is exactly d_c from the face's three masses;
  // a relative tolerance keeps that grazing case a contact despite rounding.
  const double dc = m.contact_distance_m;
  const double dc2 = dc * dc * (1.0 + 1e-9);
  const Vec3* x = c.state.position_m.data();
  const std::uint8_t* springs_at = w.mass_spring_count.data();
  auto filter = [&](Index b, Index e) {
    std::size_t k = b;
    for (Index q = b; q < e; ++q) {
      const IndexPair& p = L.list_pairs[q];
      // Debris (no spring left) takes no contact.
      if (springs_at[p.a] == 0 || springs_at[p.b] == 0) continue;
      const double dx = x[p.b].x() - x[p.a].x(), dy = x[p.b].y() - x[p.a].y(), dz = x[p.b].z() - x[p.a].z();
      const double d2 = (dx * dx + dy * dy) + dz * dz;
      if (d2 <= dc2) w.pairs[k++] = {d2, p.a, p.b};
    }
    return k - b;
  };
  const auto count = static_cast<Index>(L.list_count);
  if (L.list_count < kParallelPairs || c.parallel.threads() == 1) {
    w.pair_count = filter(0, count);
  } else {
    for (Scratch::RangeCount& rc : w.range_count) rc = Scratch::RangeCount{};
    c.parallel.ranges(count, [&](Index b, Index e, int t) {
      Scratch::RangeCount& rc = w.range_count[static_cast<std::size_t>(t)];
      rc.begin = b;
      rc.pairs = static_cast<Index>(filter(b, e));
    });
    for (const Scratch::RangeCount& rc : w.range_count) {
      if (rc.pairs > 0 && rc.begin != w.pair_count) {
        std::copy_n(w.pairs.begin() + rc.begin, rc.pairs, w.pairs.begin() + static_cast<std::ptrdiff_t>(w.pair_count));
      }
      w.pair_count += rc.pairs;
    }
  }
  c.profile.contact_pairs += static_cast<Index>(w.pair_count);
  std::sort(w.pairs.begin(), w.pairs.begin() + static_cast<std::ptrdiff_t>(w.pair_count),
            [](const ContactPair& p, const ContactPair& q) {
              if (p.dist2 != q.dist2) return p.dist2 < q.dist2;
              return p.a != q.a ? p.a < q.a : p.b < q.b;
            });
}

}  // namespace kudaku::core
