// Spring forces of a symplectic substep (docs/model.md, "One step"): the return mapping of every
// connected spring at its current length, then its force on end a, for every spring on its own
// (so any split of the springs among threads gives the same bits). The kernel is
// core/spring_kernel.cpp.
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
    const SpringKernelCounts n =
        avx2 ? spring_kernel_avx2(args, b, e, out) : spring_kernel_scalar(args, b, e, out);
    Scratch::RangeCount& rc = w.range_count[static_cast<std::size_t>(t)];
    rc.begin = b;
    rc.breaks = n.breaks;
    rc.yields = n.yields;
  });
  gather_breaks(c);
}

}  // namespace kudaku::core
