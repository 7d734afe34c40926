// Contact resolution (docs/model.md, "Contact"; the paper's 2.4, 4.2): the sorted pairs closest
// first, each mass in at most one contact (a mass already in one is skipped); a perfectly elastic
// exchange of the normal velocity (the elastic impulse along the line of centres, applied only when
// the pair approaches), then the pair pushed apart to d_c, split by inverse mass. A mass a drive
// holds counts as infinitely heavy. Sequential: each contact depends on those before it.
#include <cmath>

#include "core/phases.hpp"

namespace kudaku::core {

void contact_resolve(StepContext& c) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  if (w.pair_count == 0) return;
  const double dc = m.contact_distance_m;
  State& st = c.state;
  Index resolved = 0;
  for (std::size_t k = 0; k < w.pair_count; ++k) {
    const ContactPair& cp = w.pairs[k];
    if (w.in_contact[cp.a] || w.in_contact[cp.b]) continue;
    w.in_contact[cp.a] = w.in_contact[cp.b] = 1;
    ++resolved;
    Vec3& xa = st.position_m[cp.a];
    Vec3& xb = st.position_m[cp.b];
    Vec3& va = st.velocity_m_per_s[cp.a];
    Vec3& vb = st.velocity_m_per_s[cp.b];
    const double wa = w.inv_mass_eff[cp.a], wb = w.inv_mass_eff[cp.b];
    if (wa + wb == 0.0) continue;
    const double d = std::sqrt(cp.dist2);
    Vec3 nrm;
    if (d > 1e-12 * dc) {
      nrm = (xb - xa) / d;
    } else {
      // Coincident masses: separate along their relative velocity, or along z when at rest.
      const Vec3 rel = vb - va;
      nrm = rel.norm() > 0.0 ? Vec3(-rel / rel.norm()) : Vec3::UnitZ();
    }
    const double vn = (vb - va).dot(nrm);
    if (vn < 0.0) {
      const double j = -2.0 * vn / (wa + wb);
      va -= (j * wa) * nrm;
      vb += (j * wb) * nrm;
    }
    const double push = dc - d;
    if (push > 0.0) {
      xa -= (push * wa / (wa + wb)) * nrm;
      xb += (push * wb / (wa + wb)) * nrm;
      note_displacement(w, cp.a, xa);
      note_displacement(w, cp.b, xb);
    }
  }
  c.profile.contacts += resolved;
  for (std::size_t k = 0; k < w.pair_count; ++k) w.in_contact[w.pairs[k].a] = w.in_contact[w.pairs[k].b] = 0;
}

}  // namespace kudaku::core
