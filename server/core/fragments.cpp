// Fragments (docs/model.md, "Fragments and outcome classes"): connected components of the
// connected springs by union-find; a root is always the smallest mass index of its component, so
// the labels do not depend on the order of unions. Per body: components, the largest, debris.
#include <algorithm>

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
