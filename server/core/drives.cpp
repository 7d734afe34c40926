// Centre-of-mass drives (docs/model.md, "Drives"): a body pushed on at a constant velocity without
// holding any of its masses. Before each substep the body's centre-of-mass velocity is measured
// (summed over its masses in index order) and the difference to the drive velocity is added to
// every mass, so the internal motion (deformation, breaking) is left as it is. On the calling
// thread; a pass over the driven bodies' masses.
#include "core/phases.hpp"

namespace kudaku::core {

void center_of_mass_drives(StepContext& c, bool apply) {
  Scratch& w = c.scratch;
  if (!w.any_com_driven) return;
  const Model& m = c.model;
  State& st = c.state;
  for (std::size_t b = 0; b < m.bodies.size(); ++b) {
    if (!w.body_com_driven[b]) continue;
    const BodyInfo& body = m.bodies[b];
    Vec3 p = Vec3::Zero();
    double mass = 0.0;
    for (Index i = body.first_mass; i < body.first_mass + body.mass_count; ++i) {
      p += m.mass_kg[i] * st.velocity_m_per_s[i];
      mass += m.mass_kg[i];
    }
    const Vec3 dv = mass > 0.0 ? Vec3(m.drive_velocity_m_per_s[b] - p / mass) : Vec3::Zero();
    w.body_drive_dv[b] = dv;
    if (apply) {
      for (Index i = body.first_mass; i < body.first_mass + body.mass_count; ++i) st.velocity_m_per_s[i] += dv;
    }
  }
}

}  // namespace kudaku::core
