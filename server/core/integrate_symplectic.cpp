// The mass pass of a symplectic Euler substep (docs/model.md, "One step"): each mass sums the
// forces of its springs in the fixed order of Model::adj_* (the springs it is end a of, then
// those it is end b of) and the tool forces of the substep, then
//   v += h f / m (+ h g),  x += h v   (the new velocity moves the mass)
// and the floor: a free mass below it is put back on it and its normal velocity, if it points into
// the floor, reversed. A mass a drive holds keeps its velocity. A mass farther than the trigger
// from where the contact list was built marks the list for a rebuild.
#include "core/phases.hpp"

namespace kudaku::core {

void integrate_symplectic(StepContext& c, double h) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  State& st = c.state;
  const Index n = m.mass_count();
  const bool floor = m.floor.enabled;
  const double zf = m.floor.height_m;
  const Vec3 hg = h * m.gravity_m_per_s2;
  const bool gravity = !m.gravity_m_per_s2.isZero();
  const bool ext = w.ext_used;
  const bool com = w.any_com_driven;
  const double trigger2 = w.list_trigger2_m2;
  const double* FX = w.spring_fx.data();
  const double* FY = w.spring_fy.data();
  const double* FZ = w.spring_fz.data();
  const Index* off = m.adj_offset.data();
  const Index* aend = m.adj_a_end.data();
  const Index* sp = m.adj_spring.data();
  for (Scratch::RangeCount& rc : w.range_count) rc = Scratch::RangeCount{};
  c.parallel.ranges(n, [&](Index b, Index e, int t) {
    Vec3* X = st.position_m.data();
    Vec3* V = st.velocity_m_per_s.data();
    Index hits = 0;
    bool moved = false;
    for (Index i = b; i < e; ++i) {
      double fx = 0.0, fy = 0.0, fz = 0.0;
      for (Index k = off[i]; k < aend[i]; ++k) {
        const Index s = sp[k];
        fx += FX[s];
        fy += FY[s];
        fz += FZ[s];
      }
      for (Index k = aend[i]; k < off[i + 1]; ++k) {
        const Index s = sp[k];
        fx -= FX[s];
        fy -= FY[s];
        fz -= FZ[s];
      }
      if (ext) {
        Vec3& f = w.ext_force[i];
        fx += f.x();
        fy += f.y();
        fz += f.z();
        f.setZero();
      }
      Vec3& v = V[i];
      Vec3& x = X[i];
      const bool free = w.free_dof[i] != 0.0;
      if (free) {
        if (com) {
          const Index body = m.body_of_mass[i];
          if (w.body_com_driven[body]) v += w.body_drive_dv[body];
        }
        const double a = h * m.inv_mass[i];
        v.x() += a * fx;
        v.y() += a * fy;
        v.z() += a * fz;
        if (gravity) v += hg;
      }
      x.x() += h * v.x();
      x.y() += h * v.y();
      x.z() += h * v.z();
      if (floor && free && x.z() < zf) {
        x.z() = zf;
        if (v.z() < 0.0) v.z() = -v.z();
        ++hits;
      }
      const Vec3& x0 = w.list_position[i];
      const double ddx = x.x() - x0.x(), ddy = x.y() - x0.y(), ddz = x.z() - x0.z();
      if ((ddx * ddx + ddy * ddy) + ddz * ddz > trigger2) moved = true;
    }
    Scratch::RangeCount& rc = w.range_count[static_cast<std::size_t>(t)];
    rc.floor = hits;
    rc.moved = moved;
  });
  w.ext_used = false;
  for (const Scratch::RangeCount& rc : w.range_count) {
    c.profile.floor_contacts += rc.floor;
    if (rc.moved) w.list_dirty = true;
  }
}

}  // namespace kudaku::core
