// The symplectic mass pass's kernel (internal to core; core/integrate_symplectic.cpp): for each
// mass of a range, the sum of its springs' forces in adjacency order (+ for the springs it is end a
// of, - for those it is end b of) and its tool forces, then v += (drive) + h f / m (+ h g),
// x += h v, the floor, and the bounds of the contact candidates' displacements since the contact
// list was built, per block of the list (core/contact_broad.cpp).
//
// Two implementations with the same floating-point operations in the same order, so the same
// bits (tests/core/test_kernels.cpp): scalar (the reference) and AVX2 (a mass's x, y, z as one
// 4-wide vector; spring forces are stored as 4-double records so that one load fetches one).
#pragma once

#include <cstdint>

#include "core/types.hpp"

namespace kudaku::core {

struct MassKernelArgs {
  const double* spring_force;   // [4 ns] per spring: x, y, z, 0 of its force on end a
  const Index* adj_offset;
  const Index* adj_a_end;
  const Index* adj_spring;
  const double* inv_mass;
  const double* free_dof;       // 0: held by a drive (keeps its velocity, ignores the floor)
  const Index* mass_block;      // a contact candidate's block, or ~0
  double* block_bounds;         // [8 blocks] min x, y, z, -, max x, y, z, - of this range's masses
  const double* list_position;  // [3 n] positions at the last contact list build
  const Index* body_of_mass;
  const std::uint8_t* body_com_driven;  // null: no centre-of-mass drive acts
  const double* body_drive_dv;  // [3 bodies]
  double* ext_force;            // [3 n] null: none; read, then cleared
  double* x;                    // [3 n] positions
  double* v;                    // [3 n] velocities
  double h;                     // substep [s]
  double hg[3];                 // h g
  bool gravity;
  bool floor;
  double floor_z;
};

struct MassKernelOut {
  Index floor_hits = 0;
};

/// Masses [i0, i1). block_bounds' entries must start at +inf (min) and -inf (max).
void mass_kernel_scalar(const MassKernelArgs& a, Index i0, Index i1, MassKernelOut& out);
/// The same with AVX2; only call it when cpu_has_avx2().
void mass_kernel_avx2(const MassKernelArgs& a, Index i0, Index i1, MassKernelOut& out);

}  // namespace kudaku::core
