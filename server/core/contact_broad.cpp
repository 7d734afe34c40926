// The contact list (docs/model.md, "Contact"): every pair of surface masses (1 to 11 connected
// springs) not joined by a connected spring whose distance is within its contact distance plus the
// skin (d_c, or the tool contact distance when a tool's mass is in the pair). While no mass has
// moved more than the trigger (0.45 skin) from where the list was built, every pair that can be in
// contact is in the list; a break changes the surface and the joined pairs, so it rebuilds the list
// too. The narrow phase measures the listed pairs again, so the list never changes a result, only
// the cost (unless its capacity overflows: counted in StepProfile::contact_overflow).
//
// Build: a spatial hash of cells of edge 2 r (r the largest pair radius), filled by a counting
// sort; each candidate looks into the 8 cells its r-ball overlaps, in parallel over ranges of
// candidates, each range writing to its own part of the list, joined in order.
#include <algorithm>
#include <array>
#include <cmath>

#include "core/phases.hpp"

namespace kudaku::core {

namespace {

std::uint32_t cell_hash(std::int32_t x, std::int32_t y, std::int32_t z) {
  return (static_cast<std::uint32_t>(x) * 73856093u) ^ (static_cast<std::uint32_t>(y) * 19349663u) ^
         (static_cast<std::uint32_t>(z) * 83492791u);
}

}  // namespace

void contact_list_refresh(StepContext& c) {
  Scratch& w = c.scratch;
  if (!w.list_dirty) return;
  const Model& m = c.model;
  const State& st = c.state;
  const Index n = m.mass_count();
  const Vec3* x = st.position_m.data();
  const bool has_tools = !m.tools.empty();
  const double skin = m.contact_skin_m;
  const double r_mass = m.contact_distance_m + skin;
  const double r_tool = has_tools ? m.tool_contact_distance_m + skin : 0.0;
  const double reach = std::max(r_mass, r_tool);
  w.list_dirty = false;
  w.list_count = w.tool_list_count = 0;
  ++c.profile.contact_list_builds;
  std::copy(st.position_m.begin(), st.position_m.end(), w.list_position.begin());
  if (!m.contact_enabled || !(reach > 0.0)) {
    w.cand_count = 0;
    return;
  }
  const double r_mass2 = r_mass * r_mass, r_tool2 = r_tool * r_tool;
  const double inv_cell = 1.0 / (2.0 * reach);

  // Candidates in mass order, with their cell's bucket.
  Index nc = 0;
  for (Index i = 0; i < n; ++i) {
    const std::uint8_t k = w.mass_spring_count[i];
    if (k == 0 || k >= 12) continue;
    w.cand_mass[nc] = i;
    w.cand_pos[nc] = x[i];
    w.cand_bucket[nc] = cell_hash(static_cast<std::int32_t>(std::floor(x[i].x() * inv_cell)),
                                  static_cast<std::int32_t>(std::floor(x[i].y() * inv_cell)),
                                  static_cast<std::int32_t>(std::floor(x[i].z() * inv_cell))) &
                        w.bucket_mask;
    ++nc;
  }
  w.cand_count = nc;
  c.profile.contact_candidates = nc;

  // Counting sort of the candidates into buckets (ascending candidate order in each).
  const std::uint32_t nb = w.bucket_mask + 1;
  std::fill(w.bucket_start.begin(), w.bucket_start.end(), 0);
  for (Index k = 0; k < nc; ++k) ++w.bucket_start[w.cand_bucket[k] + 1];
  for (std::uint32_t k = 0; k < nb; ++k) w.bucket_start[k + 1] += w.bucket_start[k];
  std::copy(w.bucket_start.begin(), w.bucket_start.end() - 1, w.bucket_fill.begin());
  for (Index k = 0; k < nc; ++k) w.bucket_entries[w.bucket_fill[w.cand_bucket[k]]++] = k;

  // Pairs, taken from their lower candidate; thread t's range of candidates writes to its own
  // region of the lists (each as large as the whole list), joined in range order.
  const std::size_t cap = w.list_capacity;
  for (Scratch::RangeCount& rc : w.range_count) rc = Scratch::RangeCount{};
  c.parallel.ranges(nc, [&](Index b, Index e, int t) {
    std::uint32_t* stamp = w.stamp[static_cast<std::size_t>(t)].data();
    std::uint32_t& epoch = w.stamp_epoch[static_cast<std::size_t>(t)];
    IndexPair* out = w.list_pairs.data() + cap * static_cast<std::size_t>(t);
    IndexPair* tool_out = has_tools ? w.tool_list_pairs.data() + cap * static_cast<std::size_t>(t) : nullptr;
    std::size_t np = 0, nt = 0;
    Index overflow = 0;
    for (Index ci = b; ci < e; ++ci) {
      const Index i = w.cand_mass[ci];
      const Vec3 pi = w.cand_pos[ci];
      // Mark i's connected neighbours (a mark unique to this candidate, so no clearing).
      if (++epoch == 0) {
        std::fill(stamp, stamp + n, 0u);
        epoch = 1;
      }
      for (Index q = m.adj_offset[i]; q < m.adj_offset[i + 1]; ++q) {
        if (st.spring_connected[m.adj_spring[q]]) stamp[m.adj_mass[q]] = epoch;
      }
      const bool tool_i = has_tools && m.is_tool_mass(i);
      const auto x0 = static_cast<std::int32_t>(std::floor((pi.x() - reach) * inv_cell));
      const auto y0 = static_cast<std::int32_t>(std::floor((pi.y() - reach) * inv_cell));
      const auto z0 = static_cast<std::int32_t>(std::floor((pi.z() - reach) * inv_cell));
      // The 8 cells' buckets, each once (two cells may share a bucket).
      std::array<std::uint32_t, 8> bk;
      int nbk = 0;
      for (std::int32_t k = 0; k < 8; ++k) {
        const std::uint32_t h = cell_hash(x0 + (k & 1), y0 + ((k >> 1) & 1), z0 + ((k >> 2) & 1)) & w.bucket_mask;
        bool seen = false;
        for (int q = 0; q < nbk; ++q) seen = seen || bk[static_cast<std::size_t>(q)] == h;
        if (!seen) bk[static_cast<std::size_t>(nbk++)] = h;
      }
      for (int q = 0; q < nbk; ++q) {
        const std::uint32_t h = bk[static_cast<std::size_t>(q)];
        for (Index k = w.bucket_start[h]; k < w.bucket_start[h + 1]; ++k) {
          const Index o = w.bucket_entries[k];
          if (o <= ci) continue;
          const Vec3& po = w.cand_pos[o];
          const double dx = po.x() - pi.x(), dy = po.y() - pi.y(), dz = po.z() - pi.z();
          const double d2 = (dx * dx + dy * dy) + dz * dz;
          const Index j = w.cand_mass[o];
          const bool tool = tool_i || (has_tools && m.is_tool_mass(j));
          if (d2 > (tool ? r_tool2 : r_mass2)) continue;
          if (stamp[j] == epoch) continue;  // joined by a connected spring
          if (tool) {
            if (nt < cap) {
              tool_out[nt++] = {std::min(i, j), std::max(i, j)};
            } else {
              ++overflow;
            }
          } else if (np < cap) {
            out[np++] = {i, j};
          } else {
            ++overflow;
          }
        }
      }
    }
    Scratch::RangeCount& rc = w.range_count[static_cast<std::size_t>(t)];
    rc.begin = b;
    rc.pairs = static_cast<Index>(np);
    rc.breaks = static_cast<Index>(nt);  // (tool pairs)
    rc.overflow = overflow;
  });
  // Join the threads' regions in range order, keeping the first `cap` pairs.
  w.list_overflow = 0;
  for (std::size_t t = 0; t < w.range_count.size(); ++t) {
    const Scratch::RangeCount& rc = w.range_count[t];
    w.list_overflow += rc.overflow;
    auto join = [&](std::vector<IndexPair>& list, std::size_t& count, std::size_t found) {
      const std::size_t keep = std::min(found, cap - count);
      if (t > 0 && keep > 0) {
        std::copy_n(list.begin() + static_cast<std::ptrdiff_t>(cap * t), keep,
                    list.begin() + static_cast<std::ptrdiff_t>(count));
      }
      count += keep;
      w.list_overflow += static_cast<Index>(found - keep);
    };
    join(w.list_pairs, w.list_count, rc.pairs);
    if (has_tools) join(w.tool_list_pairs, w.tool_list_count, rc.breaks);
  }
  // The tool pairs in (a, b) order, so the tool forces are summed in an order that does not depend
  // on when the list was built.
  if (w.tool_list_count > 1) {
    std::sort(w.tool_list_pairs.begin(), w.tool_list_pairs.begin() + static_cast<std::ptrdiff_t>(w.tool_list_count),
              [](const IndexPair& p, const IndexPair& q) { return p.a != q.a ? p.a < q.a : p.b < q.b; });
  }
  c.profile.contact_overflow += w.list_overflow;
}

}  // namespace kudaku::core
