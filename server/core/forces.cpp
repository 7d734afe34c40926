// Spring forces of a symplectic substep (docs/model.md, "One step"): the return mapping of every
// connected spring at its current length, then its force on end a, for every spring on its own
// (so any split of the springs among threads gives the same bits). The kernel is
// core/spring_kernel.cpp.
#include <algorithm>

#include "core/phases.hpp"
#include "core/spring_kernel.hpp"

namespace kudaku::core {

void spring_forces(StepContext& c) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  State& st = c.state;
  const SpringKernelArgs args{m.spring_a.data(),
                              m.spring_b.data(),
                              m.spring_params.data(),
                              m.spring_gamma.data(),
                              st.position_m.data()->data(),
                              st.velocity_m_per_s.data()->data(),
                              st.spring_yield_ratio.data(),
                              st.spring_plastic_m.data(),
                              st.spring_connected.data(),
                              w.spring_force.data()};
  const bool avx2 = w.use_avx2;
  for (Scratch::RangeCount& rc : w.range_count) rc = Scratch::RangeCount{};
  c.parallel.ranges(m.spring_count(), [&](Index b, Index e, int t) {
    Index* out = w.broken_scratch.data() + b;
    SpringKernelCounts n;
    // Per body in the range: a body whose springs share their parameters takes them broadcast.
    for (std::size_t body = 0; body < m.bodies.size(); ++body) {
      const BodyInfo& bi = m.bodies[body];
      const Index s0 = std::max(b, bi.first_spring), s1 = std::min(e, bi.first_spring + bi.spring_count);
      if (s0 >= s1) continue;
      SpringKernelArgs a = args;
      if (m.body_springs_uniform[body]) {
        a.uniform_params = &m.spring_params[bi.first_spring];
        a.uniform_gamma = m.spring_gamma[bi.first_spring];
      }
      const SpringKernelCounts nb =
          avx2 ? spring_kernel_avx2(a, s0, s1, out + n.breaks) : spring_kernel_scalar(a, s0, s1, out + n.breaks);
      n.breaks += nb.breaks;
      n.yields += nb.yields;
    }
    Scratch::RangeCount& rc = w.range_count[static_cast<std::size_t>(t)];
    rc.begin = b;
    rc.breaks = n.breaks;
    rc.yields = n.yields;
  });
  gather_breaks(c);
}

}  // namespace kudaku::core
