// Fragments (docs/model.md, "Fragments and outcome classes"): connected components of the
// connected springs by union-find; a root is always the smallest mass index of its component, so
// the labels do not depend on the order of unions. Per body: components, the largest, debris.
#include <algorithm>
#include <limits>

#include "core/phases.hpp"

namespace kudaku::core {

void update_fragments(const Model& m, const State& st, Scratch& w) {
  const Index n = m.mass_count();
  const Index ns = m.spring_count();
  auto& parent = w.fragment_root;
  for (Index i = 0; i < n; ++i) parent[i] = i;
  auto find = [&parent](Index i) {
    while (parent[i] != i) {
      parent[i] = parent[parent[i]];
      i = parent[i];
    }
    return i;
  };
  for (Index s = 0; s < ns; ++s) {
    if (!st.spring_connected[s]) continue;
    const Index ra = find(m.spring_a[s]), rb = find(m.spring_b[s]);
    if (ra == rb) continue;
    if (ra < rb) {
      parent[rb] = ra;
    } else {
      parent[ra] = rb;
    }
  }
  for (Index i = 0; i < n; ++i) {
    parent[i] = find(i);
    w.fragment_size[i] = 0;
  }
  for (Index i = 0; i < n; ++i) ++w.fragment_size[parent[i]];
  for (std::size_t b = 0; b < m.bodies.size(); ++b) {
    const BodyInfo& body = m.bodies[b];
    Index count = 0, largest = 0, debris = 0;
    for (Index i = body.first_mass; i < body.first_mass + body.mass_count; ++i) {
      if (parent[i] != i) continue;
      ++count;
      largest = std::max(largest, w.fragment_size[i]);
      if (w.fragment_size[i] == 1) ++debris;
    }
    w.body_fragments[b] = count;
    w.body_largest_fragment[b] = largest;
    w.body_debris[b] = debris;
  }
}

}  // namespace kudaku::core

namespace kudaku::core {

namespace {

// Whether a and b are joined through a common neighbour c by two connected springs (in an FCC
// lattice an intact spring's ends have four common neighbours, so this settles most breaks).
bool common_neighbour(const Model& m, const State& st, Scratch& w, Index a, Index b) {
  std::uint32_t& epoch = w.frag_epoch;
  if ((epoch += 2) < 2) {  // wrapped: clear the marks
    std::fill(w.frag_mark.begin(), w.frag_mark.end(), 0u);
    epoch = 2;
  }
  for (Index q = m.adj_offset[a]; q < m.adj_offset[a + 1]; ++q) {
    if (st.spring_connected[m.adj_spring[q]]) w.frag_mark[m.adj_mass[q]] = epoch;
  }
  for (Index q = m.adj_offset[b]; q < m.adj_offset[b + 1]; ++q) {
    if (st.spring_connected[m.adj_spring[q]] && w.frag_mark[m.adj_mass[q]] == epoch) return true;
  }
  return false;
}

// Whether a and b are still connected, searched from both at once (one mass of each side in turn)
// over connected springs, looking at most `budget` masses a side: true when the searches meet,
// false when a side runs out or the budget does (then the caller recounts).
bool connected_nearby(const Model& m, const State& st, Scratch& w, Index a, Index b, Index budget) {
  std::uint32_t& epoch = w.frag_epoch;
  if ((epoch += 2) < 2) {
    std::fill(w.frag_mark.begin(), w.frag_mark.end(), 0u);
    epoch = 2;
  }
  const std::uint32_t mark[2] = {epoch, epoch + 1};
  Index* q[2] = {w.frag_queue.data(), w.frag_queue2.data()};
  Index head[2] = {0, 0}, tail[2] = {1, 1};
  q[0][0] = a;
  q[1][0] = b;
  w.frag_mark[a] = mark[0];
  w.frag_mark[b] = mark[1];
  while (true) {
    for (int side = 0; side < 2; ++side) {
      if (head[side] == tail[side] || tail[side] > budget) return false;
      const Index i = q[side][head[side]++];
      for (Index e = m.adj_offset[i]; e < m.adj_offset[i + 1]; ++e) {
        if (!st.spring_connected[m.adj_spring[e]]) continue;
        const Index j = m.adj_mass[e];
        const std::uint32_t mk = w.frag_mark[j];
        if (mk == mark[1 - side]) return true;
        if (mk != mark[side]) {
          w.frag_mark[j] = mark[side];
          q[side][tail[side]++] = j;
        }
      }
    }
  }
}

// The components of one body by breadth-first search in index order: the first mass not yet
// reached starts a component, so it is the component's smallest index, its label.
void recount_body(const Model& m, const State& st, Scratch& w, Index body) {
  const BodyInfo& info = m.bodies[body];
  std::uint32_t& epoch = w.frag_epoch;
  if ((epoch += 2) < 2) {
    std::fill(w.frag_mark.begin(), w.frag_mark.end(), 0u);
    epoch = 2;
  }
  const std::uint32_t seen = epoch;
  Index* queue = w.frag_queue.data();
  Index count = 0, largest = 0, debris = 0;
  for (Index r = info.first_mass; r < info.first_mass + info.mass_count; ++r) {
    if (w.frag_mark[r] == seen) continue;
    w.frag_mark[r] = seen;
    Index head = 0, tail = 0;
    queue[tail++] = r;
    while (head < tail) {
      const Index i = queue[head++];
      w.fragment_root[i] = r;
      for (Index e = m.adj_offset[i]; e < m.adj_offset[i + 1]; ++e) {
        if (!st.spring_connected[m.adj_spring[e]]) continue;
        const Index j = m.adj_mass[e];
        if (w.frag_mark[j] == seen) continue;
        w.frag_mark[j] = seen;
        queue[tail++] = j;
      }
    }
    w.fragment_size[r] = tail;
    ++count;
    largest = std::max(largest, tail);
    if (tail == 1) ++debris;
  }
  w.body_fragments[body] = count;
  w.body_largest_fragment[body] = largest;
  w.body_debris[body] = debris;
}

}  // namespace

void update_fragments_after_breaks(const Model& m, const State& st, Scratch& w) {
  // A break changes no component when its two masses are still connected; in an FCC lattice they
  // usually are, through one of their common neighbours or a few masses more. Past this many masses
  // a side, the body is recounted instead.
  constexpr Index kBudget = 48;
  for (std::size_t k = 0; k < w.broken_event_count; ++k) {
    const Index s = w.broken_events[k];
    const Index a = m.spring_a[s], b = m.spring_b[s];
    const Index body = m.body_of_mass[a];
    if (w.body_recount[body]) continue;
    if (common_neighbour(m, st, w, a, b)) continue;
    if (connected_nearby(m, st, w, a, b, kBudget)) continue;
    w.body_recount[body] = 1;
  }
}

void recount_fragments(const Model& m, const State& st, Scratch& w) {
  for (Index body = 0; body < m.bodies.size(); ++body) {
    if (!w.body_recount[body]) continue;
    recount_body(m, st, w, body);
    w.body_recount[body] = 0;
  }
}

}  // namespace kudaku::core
