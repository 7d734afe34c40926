// The contact list (docs/model.md, "Contact"): every pair of surface masses (1 to 11 connected
// springs) not joined by a connected spring whose distance at the list's positions is within its
// contact distance plus the skin (d_c, or the tool contact distance when a tool's mass is in the
// pair). While half the diagonal of the bounds of the candidates' displacements from there stays
// under the trigger (0.45 skin), no pair's distance differs from its listed one by more than
// 0.9 skin (a shift shared by all masses changes none), so every pair that can be in contact is in
// the list; a break adds the pairs it makes to the list (contact_list_after_breaks). The narrow
// phase measures the listed pairs again, so the list never changes a result, only the cost
// (unless its capacity overflows: counted in StepProfile::contact_overflow).
//
// Build: a dense grid of cells of edge r (the largest pair radius) over the box of the
// candidates' cells (grid_box: at most grid_capacity cells, the cells beyond clamped onto the
// box's edge), filled by a counting sort with z fastest; each candidate looks at the masses after
// it in its own cell and at every mass of the 13 cells of one half of its 26 neighbours (so each
// pair of cells is looked at once): five contiguous runs of the sorted candidates, searched by
// core/contact_kernel.cpp. With AVX2: four at a time in a copy of the sorted x in which the
// candidate's joined neighbours are hidden, so no mark is read per hit and no branch depends on
// the data but the rare one that writes a pair (a mispredicted branch costs as much as a few
// dozen instructions, and a build has little else to hide it behind). Without AVX2, or with a
// tool in the scene: two at a time, then the hits whose mark says joined dropped. Both give the
// same list. In parallel over ranges of the sorted candidates, each range writing to its own part
// of the list, joined in order.
//
// A build spread over substeps (contact.build_substeps S > 1; contact_list_refresh): in a tick's
// last substep, when the live list would reach its trigger within S + 2 substeps, the other list
// takes a snapshot (the positions the masses will have when it goes live, at their velocities now,
// and the connected springs) and finds its candidates; the next substep sorts them, and each of
// the S - 2 after it searches a share of them against the snapshot; then the springs broken since
// are added to it as contact_list_after_breaks adds them, its bounds are measured from the
// positions now, and it replaces the live list unless those already pass the trigger. It is the
// list one build at the snapshot followed by those breaks would hold (a pair the late breaks
// unjoined may be listed twice, which changes nothing: the narrow phase finds it once more,
// resolution skips it). When the live list's trigger fires first, the spread build is finished at
// once (or, when its bounds already pass the trigger, a list is built at once).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>

#include "core/contact_kernel.hpp"
#include "core/phases.hpp"

namespace kudaku::core {

namespace {

// A cell as one 64-bit key: 21 bits per axis, biased to be positive (cells beyond +-2^20 - 2 are
// clamped: 10 km at L = 1 cm; there the list would only hold more pairs, never miss one, since
// the distance test decides). A neighbour's key is the key plus a constant (no carry between the
// fields, as every field stays in [2, 2^21 - 3]).
constexpr std::int64_t kBias = std::int64_t{1} << 20;
inline std::uint64_t cell_key(double x, double y, double z, double inv_cell) {
  auto axis = [inv_cell](double v) {
    // floor(v / cell), clamped: the clamp first (so that the conversion is defined), then the
    // truncation toward zero corrected for negative fractions (the same as std::floor there,
    // without its call or branches).
    const double lim = static_cast<double>(kBias - 2);
    const double t = std::clamp(v * inv_cell, -lim, lim);
    const auto c = static_cast<std::int64_t>(t);
    return static_cast<std::uint64_t>(c - (t < static_cast<double>(c) ? 1 : 0) + kBias);
  };
  return (axis(x) << 42) | (axis(y) << 21) | axis(z);
}
constexpr std::uint64_t key_offset(std::int64_t dx, std::int64_t dy, std::int64_t dz) {
  return static_cast<std::uint64_t>(dx * (std::int64_t{1} << 42) + dy * (std::int64_t{1} << 21) + dz);
}
// Multiplicative (Fibonacci) hashing: the product's top bits depend on every bit of the key.
inline std::uint32_t bucket_of(std::uint64_t key, int bits) {
  return static_cast<std::uint32_t>((key * 0x9E3779B97F4A7C15ull) >> (64 - bits));
}
// One half of the 26 neighbour cells: (dx, dy, dz) lexicographically after (0, 0, 0).
constexpr std::array<std::uint64_t, 13> kHalf{
    key_offset(0, 0, 1),  key_offset(0, 1, -1),  key_offset(0, 1, 0),  key_offset(0, 1, 1),
    key_offset(1, -1, -1), key_offset(1, -1, 0), key_offset(1, -1, 1), key_offset(1, 0, -1),
    key_offset(1, 0, 0),  key_offset(1, 0, 1),   key_offset(1, 1, -1), key_offset(1, 1, 0),
    key_offset(1, 1, 1)};

}  // namespace

namespace {

// A cell key's block (4 x 4 x 4 cells): each 21-bit field divided by 4 (the bias is a multiple of 4).
inline std::uint64_t block_of_key(std::uint64_t key) {
  constexpr std::uint64_t f = (std::uint64_t{1} << 21) - 1;
  return (((key >> 42) & f) >> 2) << 42 | (((key >> 21) & f) >> 2) << 21 | ((key & f) >> 2);
}

// Empty bounds (min +inf, max -inf) for `blocks` blocks of 8 doubles from b on.
void clear_bounds(double* b, std::size_t blocks) {
  for (std::size_t k = 0; k < 8 * blocks; k += 8) {
    for (int j = 0; j < 4; ++j) {
      b[k + j] = Scratch::kInf;
      b[k + 4 + j] = -Scratch::kInf;
    }
  }
}

// The block id of a block key, created when missing (open addressing, linear probing).
Index block_id(const Scratch& w, ContactList& L, std::uint64_t bkey, bool create) {
  std::uint32_t h = bucket_of(bkey, w.bucket_bits);
  while (true) {
    const Index id = L.block_map_id[h];
    if (id == Scratch::kNoMass) {
      if (!create) return Scratch::kNoMass;
      const Index nid = L.block_count++;
      L.block_map_id[h] = nid;
      L.block_map_key[h] = bkey;
      L.block_key[nid] = bkey;
      clear_bounds(L.block_bounds.data() + 8 * static_cast<std::size_t>(nid), 1);
      return nid;
    }
    if (L.block_map_key[h] == bkey) return id;
    h = (h + 1) & w.block_map_mask;
  }
}

// A quarter of the squared diagonal of the union of two blocks' bounds (half the diagonal,
// squared).
inline double half_diagonal2(const double* a, const double* b) {
  double d2 = 0.0;
  for (int j = 0; j < 3; ++j) {
    const double e = std::max(a[4 + j], b[4 + j]) - std::min(a[j], b[j]);
    if (e > 0.0) d2 += e * e;
  }
  return 0.25 * d2;
}

// The largest half diagonal (squared) over the list's blocks and their neighbours; it stops at
// the first one past the trigger (the list must be rebuilt then, whatever the rest). Blocks that
// were no neighbours at the build (a block or more between them) held masses more than 4 r apart
// (cells of edge r, blocks of 4 cells): such a pair touches only after its masses moved 3 r apart,
// so the union of all blocks' bounds must keep half its diagonal under 1.4 r as well. That union
// is what sees two pieces that each move as one closing on each other from far away (their own
// bounds do not grow); it is scaled onto the trigger so that one measure says how used a list is.
double largest_half_diagonal2(Scratch& w, ContactList& L) {
  const double* B = L.block_bounds.data();
  const double trigger2 = w.list_trigger2_m2;
  double fill2 = 0.0;
  auto look = [&](const double* a, const double* b) {
    fill2 = std::max(fill2, half_diagonal2(a, b));
    return fill2 > trigger2;
  };
  double all[8];
  clear_bounds(all, 1);
  for (Index b = 0; b < L.block_count; ++b) {
    const double* bb = B + 8 * static_cast<std::size_t>(b);
    for (int j = 0; j < 3; ++j) {
      all[j] = std::min(all[j], bb[j]);
      all[4 + j] = std::max(all[4 + j], bb[4 + j]);
    }
    if (look(bb, bb)) return fill2;
    if (b < L.built_blocks) {
      for (Index q = L.block_nbr_offset[b]; q < L.block_nbr_offset[b + 1]; ++q) {
        if (look(bb, B + 8 * static_cast<std::size_t>(L.block_nbr[q]))) return fill2;
      }
    } else {
      // A block made by a late candidate: all 26 neighbours, looked up.
      for (std::int64_t dx = -1; dx <= 1; ++dx) {
        for (std::int64_t dy = -1; dy <= 1; ++dy) {
          for (std::int64_t dz = -1; dz <= 1; ++dz) {
            const Index nb = block_id(w, L, L.block_key[b] + key_offset(dx, dy, dz), false);
            if (nb == Scratch::kNoMass || nb == b) continue;
            if (look(bb, B + 8 * static_cast<std::size_t>(nb))) return fill2;
          }
        }
      }
    }
  }
  if (L.block_count == 0) return fill2;
  const double r = std::max(L.list_r_mass, L.list_r_tool);
  const double far2 = 1.96 * r * r;  // (1.4 r)^2
  const double all2 = half_diagonal2(all, all);
  if (all2 > far2) return std::max(fill2, 4.0 * trigger2 + all2);  // past the trigger, whatever it is
  return std::max(fill2, trigger2 * all2 / far2);
}

void check_trigger(Scratch& w) {
  w.bounds_pending = false;
  w.list_fill2_m2 = largest_half_diagonal2(w, w.live());
  if (w.list_fill2_m2 > w.list_trigger2_m2) w.list_dirty = true;
}

void add_bound(double* b, const Vec3& d) {
  for (int j = 0; j < 3; ++j) {
    b[j] = std::min(b[j], d[j]);
    b[4 + j] = std::max(b[4 + j], d[j]);
  }
}

// A cell key's three fields (biased cell coordinates).
inline std::array<std::int64_t, 3> key_fields(std::uint64_t key) {
  constexpr std::uint64_t f = (std::uint64_t{1} << 21) - 1;
  return {static_cast<std::int64_t>((key >> 42) & f), static_cast<std::int64_t>((key >> 21) & f),
          static_cast<std::int64_t>(key & f)};
}

// The dense grid of a build: the box of the candidates' cells (cand_key[0..nc)), one empty cell of
// padding on every side; when it would have more than grid_capacity cells, its longest axes are
// shortened around the candidates' mean cell (cells beyond are clamped onto the box's edge).
void grid_box(const Scratch& w, ContactList& L, Index nc) {
  std::array<std::int64_t, 3> lo{}, hi{};
  std::array<double, 3> mean{};
  for (int j = 0; j < 3; ++j) {
    lo[j] = std::numeric_limits<std::int64_t>::max();
    hi[j] = std::numeric_limits<std::int64_t>::min();
  }
  for (Index k = 0; k < nc; ++k) {
    const auto f = key_fields(w.cand_key[k]);
    for (int j = 0; j < 3; ++j) {
      lo[j] = std::min(lo[j], f[j]);
      hi[j] = std::max(hi[j], f[j]);
      mean[j] += static_cast<double>(f[j]);
    }
  }
  if (nc == 0) lo = hi = {0, 0, 0};
  std::array<std::int64_t, 3> dim{};
  for (int j = 0; j < 3; ++j) {
    dim[j] = hi[j] - lo[j] + 3;
    mean[j] /= std::max<double>(1.0, static_cast<double>(nc));
  }
  const auto cap = static_cast<std::int64_t>(w.grid_capacity);
  while (dim[0] * dim[1] * dim[2] > cap) {
    const int j = dim[0] >= dim[1] && dim[0] >= dim[2] ? 0 : (dim[1] >= dim[2] ? 1 : 2);
    const std::int64_t others = dim[0] * dim[1] * dim[2] / dim[j];
    const std::int64_t want = std::max<std::int64_t>(3, std::min(dim[j] - 1, cap / others));
    const std::int64_t inner = want - 2;
    lo[j] = std::clamp(static_cast<std::int64_t>(std::floor(mean[j])) - inner / 2, lo[j], hi[j] - inner + 1);
    dim[j] = want;
  }
  for (int j = 0; j < 3; ++j) {
    L.grid_lo[j] = lo[j];
    L.grid_dim[j] = static_cast<std::uint32_t>(dim[j]);
  }
}

// A cell key's dense cell in the grid of the build (clamped into the box's inner cells).
inline std::uint32_t grid_cell(const ContactList& L, std::uint64_t key) {
  const auto f = key_fields(key);
  std::int64_t c[3];
  for (int j = 0; j < 3; ++j) {
    c[j] = std::clamp<std::int64_t>(f[j] - L.grid_lo[j], 0, static_cast<std::int64_t>(L.grid_dim[j]) - 3) + 1;
  }
  return static_cast<std::uint32_t>((c[0] * L.grid_dim[1] + c[1]) * L.grid_dim[2] + c[2]);
}

}  // namespace

void merge_displacements(Scratch& w) {
  // The bounds of this mass pass replace the ones before: the pass moved every mass, and only
  // where the masses are now decides which pairs can touch now.
  ContactList& L = w.live();
  double* B = L.block_bounds.data();
  const std::size_t end = 8 * static_cast<std::size_t>(L.block_count);
  clear_bounds(B, L.block_count);
  for (std::vector<double>& tb : w.thread_bounds) {
    for (std::size_t k = 0; k < end; k += 8) {
      for (int j = 0; j < 4; ++j) {
        B[k + j] = std::min(B[k + j], tb[k + j]);
        B[k + 4 + j] = std::max(B[k + 4 + j], tb[k + 4 + j]);
        tb[k + j] = Scratch::kInf;
        tb[k + 4 + j] = -Scratch::kInf;
      }
    }
  }
  w.bounds_pending = true;
}

void note_displacement(Scratch& w, Index i, const Vec3& x) {
  ContactList& L = w.live();
  const Index b = L.mass_block[i];
  if (b == Scratch::kNoMass) return;
  add_bound(L.block_bounds.data() + 8 * static_cast<std::size_t>(b), x - L.list_position[i]);
  w.bounds_pending = true;
}

namespace {

// The first part of a build of list L: its positions (where the masses will be lead_s from now at
// their velocities now; 0: where they are), its candidates in mass order with their cells and
// blocks, and the blocks' neighbours. A spread build (snapshot) keeps the connected springs of now
// for its searches.
void build_begin(StepContext& c, ContactList& L, bool snapshot, double lead_s) {
  Scratch& w = c.scratch;
  const Model& m = c.model;
  const State& st = c.state;
  const Index n = m.mass_count();
  const Vec3* x = st.position_m.data();
  const bool has_tools = !m.tools.empty();
  const double skin = m.contact_skin_m;
  const double r_mass = m.contact_distance_m + skin;
  const double r_tool = has_tools ? m.tool_contact_distance_m + skin : 0.0;
  const double reach = std::max(r_mass, r_tool);
  static_assert(Scratch::kNoMass == ~Index{0}, "kNoMass is all bits set (memset 0xff)");
  std::memset(L.block_map_id.data(), 0xff, L.block_map_id.size() * sizeof(Index));
  std::memset(L.mass_block.data(), 0xff, L.mass_block.size() * sizeof(Index));
  L.block_count = L.built_blocks = 0;
  L.list_count = L.tool_list_count = 0;
  L.list_overflow = 0;
  L.late_count = 0;
  L.searched = 0;
  L.sorted = false;
  L.pending_count = 0;
  std::memset(L.in_list.data(), 0, L.in_list.size());
  std::memset(L.late_head.data(), 0xff, L.late_head.size() * sizeof(Index));
  ++c.profile.contact_list_builds;
  if (lead_s > 0.0) {
    const Vec3* v = st.velocity_m_per_s.data();
    for (Index i = 0; i < n; ++i) L.list_position[i] = x[i] + lead_s * v[i];
  } else {
    std::memcpy(L.list_position.data()->data(), st.position_m.data()->data(), sizeof(Vec3) * st.position_m.size());
  }
  const Vec3* lp = L.list_position.data();
  if (snapshot) {
    std::memcpy(L.conn.data(), st.spring_connected.data(), st.spring_connected.size());
    L.search_conn = L.conn.data();
  } else {
    L.search_conn = st.spring_connected.data();
  }
  if (!m.contact_enabled || !(reach > 0.0)) {
    L.cand_count = 0;
    L.sorted = true;
    return;
  }
  const double inv_cell = 1.0 / reach;
  L.list_r_mass = r_mass;
  L.list_r_tool = r_tool;
  L.list_inv_cell = inv_cell;
  // Candidates in mass order, with their cell key and its bucket.
  Index nc = 0;
  for (Index i = 0; i < n; ++i) {  // without a branch: surface and interior masses alternate
    const std::uint8_t k = w.mass_spring_count[i];
    w.cand_mass[nc] = i;
    nc += (k != 0 && k < 12) ? 1 : 0;
  }
  for (Index q = 0; q < nc; ++q) {
    const Index i = w.cand_mass[q];
    const std::uint64_t key = cell_key(lp[i].x(), lp[i].y(), lp[i].z(), inv_cell);
    L.in_list[i] = 1;
    w.cand_key[q] = key;
    const Index b = block_id(w, L, block_of_key(key), true);
    L.mass_block[i] = b;
    double* bb = L.block_bounds.data() + 8 * static_cast<std::size_t>(b);
    add_bound(bb, x[i] - lp[i]);
  }
  L.cand_count = nc;
  // Each block's existing half-shell neighbour blocks.
  L.built_blocks = L.block_count;
  {
    Index q = 0;
    for (Index b = 0; b < L.block_count; ++b) {
      L.block_nbr_offset[b] = q;
      for (const std::uint64_t d : kHalf) {
        const Index nb = block_id(w, L, L.block_key[b] + d, false);
        if (nb != Scratch::kNoMass) L.block_nbr[q++] = nb;
      }
    }
    L.block_nbr_offset[L.block_count] = q;
  }
}

// The second part of a build: the dense grid and the candidates sorted by cell.
void build_sort(StepContext& c, ContactList& L) {
  Scratch& w = c.scratch;
  const Vec3* lp = L.list_position.data();
  const Index nc = L.cand_count;
  L.sorted = true;
  if (nc == 0) return;

  // The dense grid: the candidates' cells clamped to a box of at most grid_capacity cells
  // (padded by one empty layer on every side), z fastest. Clamping moves two cells at most one
  // apart to cells at most one apart, so every pair within reach is still in the same or
  // neighbouring cells (far debris only shares the box's outer cells with others, and the
  // distance test decides).
  grid_box(w, L, nc);
  const std::size_t cells = static_cast<std::size_t>(L.grid_dim[0]) * L.grid_dim[1] * L.grid_dim[2];
  // Counting sort of the candidates by cell (stable: mass order in each cell); afterwards
  // gs[c] is where cell c begins and gs[c + 1] where it ends.
  Index* __restrict gs = L.grid_start.data();
  std::memset(gs, 0, (cells + 2) * sizeof(Index));
  for (Index k = 0; k < nc; ++k) {
    const std::uint32_t gc = grid_cell(L, w.cand_key[k]);
    w.cand_cell[k] = gc;
    ++gs[gc + 2];
  }
  {
    // The running sum in a register: each entry's add no longer waits for the store before it.
    Index sum = gs[1];
    for (std::size_t k = 2; k < cells + 2; ++k) {
      sum += gs[k];
      gs[k] = sum;
    }
  }
  for (Index k = 0; k < nc; ++k) {
    const Index e = gs[w.cand_cell[k] + 1]++;
    const Index i = w.cand_mass[k];
    L.sorted_mass[e] = i;
    L.sorted_of[i] = e;
    L.sorted_cell[e] = w.cand_cell[k];
    L.sorted_pos[e] = lp[i];
    L.sorted_x[e] = lp[i].x();
    L.sorted_y[e] = lp[i].y();
    L.sorted_z[e] = lp[i].z();
  }
}

// The pairs of the sorted candidates [b0, e0) of list L, appended to its lists. Each candidate
// looks at the masses after it in its own cell and at the 13 cells of one half of its neighbours:
// with z fastest these are four contiguous runs of the sorted candidates (the rest of its cell
// and the cell above it; the three cells (0, 1, -1..1); (1, -1, -1..1), (1, 0, -1..1),
// (1, 1, -1..1)). Thread t's range writes to its own region of the lists (thread 0 after the
// pairs found before), joined in range order.
void build_search(StepContext& c, ContactList& L, Index b0, Index e0) {
  Scratch& w = c.scratch;
  const Model& m = c.model;
  const Index n = m.mass_count();
  const Index nc = L.cand_count;
  L.searched = e0;
  if (e0 <= b0) return;
  const bool has_tools = !m.tools.empty();
  const double r_mass2 = L.list_r_mass * L.list_r_mass, r_tool2 = L.list_r_tool * L.list_r_tool;
  const std::size_t cap = w.list_capacity;
  const Index* __restrict gs = L.grid_start.data();
  const std::int64_t Dz = L.grid_dim[2], Dyz = static_cast<std::int64_t>(L.grid_dim[1]) * Dz;
  const std::array<std::int64_t, 4> run_base{Dz, Dyz - Dz, Dyz, Dyz + Dz};
  const double reach2 = std::max(r_mass2, r_tool2);
  for (Scratch::RangeCount& rc : w.range_count) rc = Scratch::RangeCount{};
  const bool avx2 = w.use_avx2;
  const std::size_t base0 = L.list_count, tool_base0 = L.tool_list_count;
  auto search = [&]<bool kTools>(Index b, Index e, int t) {
    std::uint32_t* __restrict stamp = w.stamp[static_cast<std::size_t>(t)].data();
    std::uint32_t& epoch = w.stamp_epoch[static_cast<std::size_t>(t)];
    // Thread 0 writes after the pairs already in the list; its room is what is left of it.
    const std::size_t first = t == 0 ? base0 : 0, tool_first = t == 0 ? tool_base0 : 0;
    IndexPair* __restrict out = L.list_pairs.data() + cap * static_cast<std::size_t>(t) + first;
    IndexPair* __restrict tool_out =
        kTools ? L.tool_list_pairs.data() + cap * static_cast<std::size_t>(t) + tool_first : nullptr;
    const std::size_t room = cap - first, tool_room = cap - tool_first;
    const std::uint32_t* __restrict scell = L.sorted_cell.data();
    const Index* __restrict smass = L.sorted_mass.data();
    const double* __restrict sx = L.sorted_x.data();
    const double* __restrict sy = L.sorted_y.data();
    const double* __restrict sz = L.sorted_z.data();
    Index* __restrict hits = w.hits[static_cast<std::size_t>(t)].data();
    const std::uint8_t* __restrict conn = L.search_conn;
    const Index* __restrict adj_off = m.adj_offset.data();
    const Index* __restrict adj_spring = m.adj_spring.data();
    const Index* __restrict adj_mass = m.adj_mass.data();
    std::size_t np = 0, nt = 0;
    Index overflow = 0;
    // The thread's copy of the sorted x, in which each candidate hides its joined neighbours.
    double* __restrict hidden_x = w.hidden_x[static_cast<std::size_t>(t)].data();
    const Index* __restrict sorted_of = L.sorted_of.data();
    const std::uint8_t* __restrict in_build = L.in_list.data();
    const Index spare = nc + 4;  // a slot past the sorted candidates and their SIMD padding
    constexpr double kFar = std::numeric_limits<double>::max();
    constexpr Index kMaxHidden = 32;  // more springs at a mass (none on a lattice): the scalar path
    if (!kTools && avx2) std::memcpy(hidden_x, sx, (static_cast<std::size_t>(nc) + 5) * sizeof(double));
    for (Index se = b; se < e; ++se) {
      const Index i = smass[se];
      const std::int64_t gc = scell[se];
      const double px = sx[se], py = sy[se], pz = sz[se];
      ContactRuns runs;
      runs.begin[0] = se + 1;  // the rest of its cell, and the cell above it
      runs.end[0] = gs[gc + 2];
      for (int r = 0; r < 4; ++r) {
        runs.begin[r + 1] = gs[gc + run_base[static_cast<std::size_t>(r)] - 1];
        runs.end[r + 1] = gs[gc + run_base[static_cast<std::size_t>(r)] + 2];
      }
      const Index qb = adj_off[i], qe = adj_off[i + 1];
      if (!kTools && avx2 && qe - qb <= kMaxHidden) {
        // Hide i's neighbours joined by a connected spring that are candidates (at their sorted
        // place; the others at the spare slot), test, and put them back. No branch on the data.
        Index hidden[kMaxHidden];
        for (Index q = qb; q < qe; ++q) {
          const Index j = adj_mass[q];
          const Index on = conn[adj_spring[q]] & in_build[j];
          const Index k = spare + (sorted_of[j] - spare) * on;
          hidden[q - qb] = k;
          hidden_x[k] = kFar;
        }
        const std::size_t np1 = contact_pairs_avx2(hidden_x, sy, sz, smass, runs, i, px, py, pz, reach2, out, np, room);
        for (Index q = 0; q < qe - qb; ++q) hidden_x[hidden[q]] = sx[hidden[q]];
        if (np1 <= room) {
          np = np1;
          continue;
        }
        // The list is full: this candidate's pairs once more by the scalar path, which counts
        // the ones dropped (np1 > room: nothing was written past room).
      }
      // Mark i's connected neighbours (a mark unique to this candidate, so no clearing; the mark of
      // a broken spring goes to the spare slot n, which is no mass: no branch on the data).
      if (++epoch == 0) {
        std::fill(stamp, stamp + n + 1, 0u);
        epoch = 1;
      }
      for (Index q = adj_off[i], qe = adj_off[i + 1]; q < qe; ++q) {
        const Index on = conn[adj_spring[q]];
        stamp[n + (adj_mass[q] - n) * on] = epoch;
      }
      const Index nh = contact_hits_sse2(sx, sy, sz, runs, px, py, pz, reach2, hits);
      const bool tool_i = kTools && m.is_tool_mass(i);
      for (Index q = 0; q < nh; ++q) {
        const Index k = hits[q];
        const Index j = smass[k];
        if (stamp[j] == epoch) continue;  // joined by a connected spring
        if (kTools) {
          const bool tool = tool_i || m.is_tool_mass(j);
          const double dx = sx[k] - px, dy = sy[k] - py, dz = sz[k] - pz;
          const double d2 = (dx * dx + dy * dy) + dz * dz;
          if (!tool) {
            if (d2 > r_mass2) continue;
          } else if (reach2 > r_tool2) {
            if (d2 > r_tool2) continue;
          }
          if (tool) {
            if (nt < tool_room) {
              tool_out[nt++] = {std::min(i, j), std::max(i, j)};
            } else {
              ++overflow;
            }
            continue;
          }
        }
        if (np < room) {
          out[np++] = ordered_pair(i, j);
        } else {
          ++overflow;
        }
      }
    }
    Scratch::RangeCount& rc = w.range_count[static_cast<std::size_t>(t)];
    rc.begin = b;
    rc.pairs = static_cast<Index>(np);
    rc.breaks = static_cast<Index>(nt);  // (tool pairs)
    rc.overflow = overflow;
  };
  c.parallel.ranges(e0 - b0, [&](Index b, Index e, int t) {
    if (has_tools) {
      search.template operator()<true>(b0 + b, b0 + e, t);
    } else {
      search.template operator()<false>(b0 + b, b0 + e, t);
    }
  });
  // Join the threads' regions in range order, keeping the first `cap` pairs.
  for (std::size_t t = 0; t < w.range_count.size(); ++t) {
    const Scratch::RangeCount& rc = w.range_count[t];
    L.list_overflow += rc.overflow;
    auto join = [&](std::vector<IndexPair>& list, std::size_t& count, std::size_t found) {
      const std::size_t keep = std::min(found, cap - count);
      if (t > 0 && keep > 0) {
        std::copy_n(list.begin() + static_cast<std::ptrdiff_t>(cap * t), keep,
                    list.begin() + static_cast<std::ptrdiff_t>(count));
      }
      count += keep;
      L.list_overflow += static_cast<Index>(found - keep);
    };
    join(L.list_pairs, L.list_count, rc.pairs);
    if (has_tools) join(L.tool_list_pairs, L.tool_list_count, rc.breaks);
  }
}

// The tool pairs in (a, b) order, so the tool forces are summed in an order that does not depend
// on when the list was built.
void sort_tool_pairs(ContactList& L) {
  if (L.tool_list_count > 1) {
    std::sort(L.tool_list_pairs.begin(), L.tool_list_pairs.begin() + static_cast<std::ptrdiff_t>(L.tool_list_count),
              [](const IndexPair& p, const IndexPair& q) { return p.a != q.a ? p.a < q.a : p.b < q.b; });
  }
}

bool add_breaks(StepContext& c, ContactList& L, const Index* springs, std::size_t count);

// The largest half diagonal (squared) of list N's bounds of where its candidates are now (every
// block has one). Before the breaks since its snapshot are added it has no late candidates, and
// its candidates are still those of build_begin's cand_mass (no build began since).
double fill_now2(StepContext& c, ContactList& N) {
  double* B = N.block_bounds.data();
  clear_bounds(B, N.block_count);
  const Vec3* x = c.state.position_m.data();
  const Index* cand = c.scratch.cand_mass.data();
  for (Index q = 0; q < N.cand_count; ++q) {
    const Index i = cand[q];
    add_bound(B + 8 * static_cast<std::size_t>(N.mass_block[i]), x[i] - N.list_position[i]);
  }
  return largest_half_diagonal2(c.scratch, N);
}

// A spread build's end: the rest of its search, the breaks since its snapshot added, its bounds
// measured from the positions now. Returns whether it went live (it is dropped when it is already
// past its trigger: looked at first, before the rest of the search).
bool build_end_spread(StepContext& c, ContactList& N) {
  Scratch& w = c.scratch;
  w.building = false;
  if (fill_now2(c, N) > w.list_trigger2_m2) return false;
  if (!N.sorted) build_sort(c, N);
  build_search(c, N, N.searched, N.cand_count);
  sort_tool_pairs(N);
  if (!add_breaks(c, N, N.pending_breaks.data(), N.pending_count)) return false;
  N.pending_count = 0;
  // The late candidates' bounds are of where they are now too (add_late_candidate).
  const double fill2 = largest_half_diagonal2(w, N);
  if (fill2 > w.list_trigger2_m2) return false;
  ++c.profile.contact_list_spread;
  c.profile.contact_overflow += N.list_overflow;
  w.live_list = 1 - w.live_list;
  w.list_fill2_m2 = fill2;
  w.list_fill_before_m = std::sqrt(fill2);
  w.bounds_pending = false;
  return true;
}

}  // namespace

void contact_list_refresh(StepContext& c, ListWork work) {
  const bool advance = work != ListWork::kCheck;
  Scratch& w = c.scratch;
  if (w.bounds_pending && !w.list_dirty) check_trigger(w);
  const double trigger = std::sqrt(w.list_trigger2_m2);
  if (advance && !w.list_dirty) {
    // How fast the live list's largest half diagonal grew over the last substep.
    const double fill = std::sqrt(w.list_fill2_m2);
    if (fill > w.list_fill_before_m) w.list_rate_m = fill - w.list_fill_before_m;
    w.list_fill_before_m = fill;
  }
  if (w.list_dirty) {
    // The live list may miss a pair now: a spread build is finished at once (a substep after its
    // snapshot it is still within its trigger unless the masses move very fast), else a build.
    w.list_dirty = false;
    if (w.building && build_end_spread(c, w.other())) return;
    ContactList& N = w.other();
    build_begin(c, N, false, 0.0);
    build_sort(c, N);
    build_search(c, N, 0, N.cand_count);
    sort_tool_pairs(N);
    c.profile.contact_overflow += N.list_overflow;
    w.live_list = 1 - w.live_list;
    w.list_fill2_m2 = 0.0;
    w.list_fill_before_m = 0.0;
    w.bounds_pending = false;
    return;
  }
  if (!advance || w.build_substeps <= 1) return;
  if (w.building) {
    // A substep for the sort (with 3 or more substeps), then a share of the search in each.
    ContactList& N = w.other();
    if (!N.sorted) {
      build_sort(c, N);
      return;
    }
    const auto slices = static_cast<Index>(w.build_substeps == 2 ? 1 : w.build_substeps - 2);
    const Index share = (N.cand_count + slices - 1) / slices;
    build_search(c, N, N.searched, std::min<Index>(N.cand_count, N.searched + share));
    if (N.searched < N.cand_count) return;
    build_end_spread(c, N);  // when it is already past its trigger, the live list stays
  } else if (work == ListWork::kAdvanceOrStart && c.model.contact_enabled) {
    // Start (in a tick's last substep, so that the first part of the build and the sort fall in
    // two ticks) when the live list would reach its trigger within the build's substeps and two
    // more, at the rate its largest half diagonal grew over the last substep.
    const double fill = std::sqrt(w.list_fill2_m2);
    const auto S = static_cast<double>(w.build_substeps);
    if (fill + w.list_rate_m * (S + 2.0) >= trigger) {
      // Its positions are where the masses will be when it goes live, at their velocities now.
      const double h = c.model.dt_s / static_cast<double>(c.model.substeps);
      build_begin(c, w.other(), true, (S - 1.0) * h);
      if (w.build_substeps == 2) build_sort(c, w.other());
      w.building = true;
    }
  }
}

}  // namespace kudaku::core

namespace kudaku::core {

namespace {
// A late candidate's pairs in list L: the build's candidates in the 27 cells around its list
// position, and the late candidates before it, within the pair radius at the list positions, not
// joined. Returns false when the lists are full.
bool add_late_candidate(StepContext& c, ContactList& L, Index v) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  const bool has_tools = !m.tools.empty();
  const std::size_t cap = w.list_capacity;
  std::uint32_t* stamp = w.stamp[0].data();
  std::uint32_t& epoch = w.stamp_epoch[0];
  if (++epoch == 0) {
    std::fill(w.stamp[0].begin(), w.stamp[0].end(), 0u);
    epoch = 1;
  }
  for (Index q = m.adj_offset[v]; q < m.adj_offset[v + 1]; ++q) {
    if (c.state.spring_connected[m.adj_spring[q]]) stamp[m.adj_mass[q]] = epoch;
  }
  const Vec3 p0 = L.list_position[v];
  const bool tool_v = has_tools && m.is_tool_mass(v);
  const double r_mass2 = L.list_r_mass * L.list_r_mass, r_tool2 = L.list_r_tool * L.list_r_tool;
  bool ok = true;
  auto consider = [&](Index j, const Vec3& pj) {
    if (!ok || j == v || stamp[j] == epoch) return;
    const double dx = pj.x() - p0.x(), dy = pj.y() - p0.y(), dz = pj.z() - p0.z();
    const double d2 = (dx * dx + dy * dy) + dz * dz;
    const bool tool = tool_v || (has_tools && m.is_tool_mass(j));
    if (d2 > (tool ? r_tool2 : r_mass2)) return;
    std::vector<IndexPair>& list = tool ? L.tool_list_pairs : L.list_pairs;
    std::size_t& count = tool ? L.tool_list_count : L.list_count;
    if (count >= cap) {
      ok = false;
      return;
    }
    list[count++] = {std::min(v, j), std::max(v, j)};
  };
  const std::uint64_t key = cell_key(p0.x(), p0.y(), p0.z(), L.list_inv_cell);
  // The build's candidates in the 27 cells around it: nine runs of the dense grid (z fastest).
  if (L.cand_count > 0) {
    const std::int64_t gc = grid_cell(L, key);
    const std::int64_t Dz = L.grid_dim[2], Dyz = static_cast<std::int64_t>(L.grid_dim[1]) * Dz;
    for (std::int64_t dx = -1; dx <= 1; ++dx) {
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        const std::int64_t base = gc + dx * Dyz + dy * Dz;
        for (Index k = L.grid_start[base - 1]; k < L.grid_start[base + 2]; ++k) {
          consider(L.sorted_mass[k], L.sorted_pos[k]);
        }
      }
    }
  }
  // The late candidates, from their own hash grid (chains per bucket).
  for (std::int64_t dx = -1; dx <= 1; ++dx) {
    for (std::int64_t dy = -1; dy <= 1; ++dy) {
      for (std::int64_t dz = -1; dz <= 1; ++dz) {
        const std::uint64_t nk = key + key_offset(dx, dy, dz);
        for (Index u = L.late_head[bucket_of(nk, w.bucket_bits)]; u != Scratch::kNoMass; u = L.late_next[u]) {
          if (L.late_key[u] == nk) consider(u, L.list_position[u]);
        }
      }
    }
  }
  const Index blk = block_id(w, L, block_of_key(key), true);
  L.mass_block[v] = blk;
  add_bound(L.block_bounds.data() + 8 * static_cast<std::size_t>(blk), c.state.position_m[v] - p0);
  const std::uint32_t h = bucket_of(key, w.bucket_bits);
  L.late_key[v] = key;
  L.late_next[v] = L.late_head[h];
  L.late_head[h] = v;
  ++L.late_count;
  L.in_list[v] = 1;
  return ok;
}

// Adds to list L the pairs the breaks of springs[0..count) made; false when the lists are full.
bool add_breaks(StepContext& c, ContactList& L, const Index* springs, std::size_t count) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  if (count == 0 || !m.contact_enabled || w.list_capacity == 0) return true;
  auto is_cand = [&](Index i) {
    const std::uint8_t k = w.mass_spring_count[i];
    return k != 0 && k < 12;
  };
  const bool has_tools = !m.tools.empty();
  const std::size_t tool_count0 = L.tool_list_count;
  bool ok = true;
  for (std::size_t q = 0; q < count && ok; ++q) {
    const Index a = m.spring_a[springs[q]], b = m.spring_b[springs[q]];
    const bool new_a = is_cand(a) && !L.in_list[a];
    const bool new_b = is_cand(b) && !L.in_list[b];
    // A new candidate's search finds every pair it has, the one this break unjoined included.
    if (new_a && !add_late_candidate(c, L, a)) ok = false;
    if (new_b && ok && !add_late_candidate(c, L, b)) ok = false;
    if (!new_a && !new_b && is_cand(a) && is_cand(b)) {
      const bool tool = has_tools && (m.is_tool_mass(a) || m.is_tool_mass(b));
      std::vector<IndexPair>& list = tool ? L.tool_list_pairs : L.list_pairs;
      std::size_t& n = tool ? L.tool_list_count : L.list_count;
      if (n >= w.list_capacity) {
        ok = false;
      } else {
        list[n++] = {a, b};
      }
    }
  }
  if (ok && L.tool_list_count > tool_count0) sort_tool_pairs(L);
  return ok;
}
}  // namespace

void contact_list_after_breaks(StepContext& c, const Index* springs, std::size_t count) {
  Scratch& w = c.scratch;
  if (count == 0) return;
  if (w.building) {
    // The spread build adds them when it is done (each spring breaks once: room for all).
    ContactList& N = w.other();
    std::copy_n(springs, count, N.pending_breaks.begin() + static_cast<std::ptrdiff_t>(N.pending_count));
    N.pending_count += count;
  }
  if (w.list_dirty) return;
  if (!add_breaks(c, w.live(), springs, count)) {
    w.list_dirty = true;
  } else {
    w.bounds_pending = true;  // a late candidate's bound
  }
}

}  // namespace kudaku::core
