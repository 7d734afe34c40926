// The mass pass of a symplectic Euler substep (docs/model.md, "One step"): each mass sums the
// forces of its springs in the fixed order of Model::adj_* and the tool forces of the substep, then
//   v += h f / m (+ h g),  x += h v   (the new velocity moves the mass)
// and the floor: a free mass below it is put back on it and its normal velocity, if it points into
// the floor, reversed. A mass a drive holds keeps its velocity; a centre-of-mass drive's velocity
// change is added first. The kernel (scalar or AVX2, the same bits) is core/mass_kernel.cpp; the
// bounds of the candidates' displacements it returns decide whether the contact list is rebuilt.
#include "core/mass_kernel.hpp"
#include "core/phases.hpp"

namespace kudaku::core {

void integrate_symplectic(StepContext& c, double h) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  State& st = c.state;
  MassKernelArgs a{};
  a.spring_force = w.spring_force.data();
  a.adj_offset = m.adj_offset.data();
  a.adj_a_end = m.adj_a_end.data();
  a.adj_spring = m.adj_spring.data();
  a.inv_mass = m.inv_mass.data();
  a.free_dof = w.free_dof.data();
  a.mass_block = w.live().mass_block.data();
  a.list_position = w.live().list_position.data()->data();
  a.body_of_mass = m.body_of_mass.data();
  a.body_com_driven = w.any_com_driven ? w.body_com_driven.data() : nullptr;
  a.body_drive_dv = w.body_drive_dv.data()->data();
  a.ext_force = w.ext_used ? w.ext_force.data()->data() : nullptr;
  a.x = st.position_m.data()->data();
  a.v = st.velocity_m_per_s.data()->data();
  a.h = h;
  for (int j = 0; j < 3; ++j) a.hg[j] = h * m.gravity_m_per_s2[j];
  a.gravity = !m.gravity_m_per_s2.isZero();
  a.floor = m.floor.enabled;
  a.floor_z = m.floor.height_m;
  const bool avx2 = w.use_avx2;
  for (Scratch::RangeCount& rc : w.range_count) rc = Scratch::RangeCount{};
  c.parallel.ranges(m.mass_count(), [&](Index b, Index e, int t) {
    Scratch::RangeCount& rc = w.range_count[static_cast<std::size_t>(t)];
    MassKernelOut out;
    MassKernelArgs at = a;
    at.block_bounds = w.thread_bounds[static_cast<std::size_t>(t)].data();
    if (avx2) {
      mass_kernel_avx2(at, b, e, out);
    } else {
      mass_kernel_scalar(at, b, e, out);
    }
    rc.floor = out.floor_hits;
  });
  w.ext_used = false;
  for (const Scratch::RangeCount& rc : w.range_count) c.profile.floor_contacts += rc.floor;
  merge_displacements(w);
}

}  // namespace kudaku::core
