// The symplectic spring pass's kernel (internal to core; core/forces.cpp): for each spring of a
// range, the return mapping at its current length (core/spring_law.hpp, update_spring_state), then
// its force on end a, f u with f = k1 (l - L - l_c) + gamma dl/dt (eq. 1 at the mapped state, which
// is the force of eq. 2 for a spring that just hardened).
//
// Two implementations with the same floating-point operations in the same order, so the same bits
// (tests/core/test_spring_kernel.cpp): a scalar one, the reference and the fallback, and an AVX2
// one that takes four springs at a time (used when the CPU has AVX2; never FMA, which would round
// differently).
#pragma once

#include <cstdint>

#include "core/spring_law.hpp"
#include "core/types.hpp"

namespace kudaku::core {

struct SpringKernelArgs {
  const Index* spring_a;
  const Index* spring_b;
  const SpringParams* params;
  const double* gamma;
  const double* x;       // positions, 3 per mass
  const double* v;       // velocities, 3 per mass
  double* yield_ratio;   // state, updated by the mapping
  double* plastic_m;
  std::uint8_t* connected;
  double* force;         // out: [4 ns] per spring x, y, z, 0 of its force on end a [N]
  // Set when every spring of the range has these parameters and this gamma (the springs of one
  // body): then params and gamma are not read per spring (the same values, so the same bits).
  const SpringParams* uniform_params = nullptr;
  double uniform_gamma = 0.0;
};

struct SpringKernelCounts {
  Index breaks = 0;  ///< springs broken (their indices written to breaks_out in ascending order)
  Index yields = 0;  ///< springs hardened
};

/// Springs [s0, s1).
SpringKernelCounts spring_kernel_scalar(const SpringKernelArgs& a, Index s0, Index s1,
                                        Index* breaks_out);
/// The same with AVX2; only call it when cpu_has_avx2().
SpringKernelCounts spring_kernel_avx2(const SpringKernelArgs& a, Index s0, Index s1,
                                      Index* breaks_out);
bool cpu_has_avx2();

}  // namespace kudaku::core
