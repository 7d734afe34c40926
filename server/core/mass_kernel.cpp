#include "core/mass_kernel.hpp"

#include <algorithm>
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define KUDAKU_X86 1
#endif

namespace kudaku::core {

void mass_kernel_scalar(const MassKernelArgs& a, Index i0, Index i1, MassKernelOut& out) {
  const double* F = a.spring_force;
  for (Index i = i0; i < i1; ++i) {
    double f[3] = {0.0, 0.0, 0.0};
    for (Index k = a.adj_offset[i], ke = a.adj_a_end[i]; k < ke; ++k) {
      const double* fs = F + 4 * static_cast<std::size_t>(a.adj_spring[k]);
      for (int j = 0; j < 3; ++j) f[j] = f[j] + fs[j];
    }
    for (Index k = a.adj_a_end[i], ke = a.adj_offset[i + 1]; k < ke; ++k) {
      const double* fs = F + 4 * static_cast<std::size_t>(a.adj_spring[k]);
      for (int j = 0; j < 3; ++j) f[j] = f[j] - fs[j];
    }
    const std::size_t o = 3 * static_cast<std::size_t>(i);
    if (a.ext_force) {
      for (int j = 0; j < 3; ++j) {
        f[j] = f[j] + a.ext_force[o + j];
        a.ext_force[o + j] = 0.0;
      }
    }
    double v[3] = {a.v[o], a.v[o + 1], a.v[o + 2]};
    const bool free = a.free_dof[i] != 0.0;
    if (free) {
      if (a.body_com_driven && a.body_com_driven[a.body_of_mass[i]]) {
        const double* dv = a.body_drive_dv + 3 * static_cast<std::size_t>(a.body_of_mass[i]);
        for (int j = 0; j < 3; ++j) v[j] = v[j] + dv[j];
      }
      const double s = a.h * a.inv_mass[i];
      for (int j = 0; j < 3; ++j) v[j] = v[j] + s * f[j];
      if (a.gravity) {
        for (int j = 0; j < 3; ++j) v[j] = v[j] + a.hg[j];
      }
    }
    double p[3];
    for (int j = 0; j < 3; ++j) p[j] = a.x[o + j] + a.h * v[j];
    if (a.floor && free && p[2] < a.floor_z) {
      p[2] = a.floor_z;
      if (v[2] < 0.0) v[2] = -v[2];
      ++out.floor_hits;
    }
    for (int j = 0; j < 3; ++j) {
      a.v[o + j] = v[j];
      a.x[o + j] = p[j];
    }
    const Index blk = a.mass_block[i];
    if (blk != ~Index{0}) {
      double* bb = a.block_bounds + 8 * static_cast<std::size_t>(blk);
      for (int j = 0; j < 3; ++j) {
        const double d = p[j] - a.list_position[o + j];
        bb[j] = std::min(bb[j], d);
        bb[4 + j] = std::max(bb[4 + j], d);
      }
    }
  }
}

#if KUDAKU_X86
__attribute__((target("avx2"))) void mass_kernel_avx2(const MassKernelArgs& a, Index i0, Index i1,
                                                      MassKernelOut& out) {
  // Local copies: the stores below cannot then make the compiler reload the arguments.
  const double* __restrict F = a.spring_force;
  const Index* __restrict off = a.adj_offset;
  const Index* __restrict aend = a.adj_a_end;
  const Index* __restrict adj = a.adj_spring;
  const double* __restrict inv_mass = a.inv_mass;
  const double* __restrict free_dof = a.free_dof;
  const Index* __restrict mass_block = a.mass_block;
  double* __restrict block_bounds = a.block_bounds;
  const double* __restrict list_position = a.list_position;
  const Index* __restrict body_of_mass = a.body_of_mass;
  const std::uint8_t* __restrict com = a.body_com_driven;
  const double* __restrict drive_dv = a.body_drive_dv;
  double* __restrict ext = a.ext_force;
  double* __restrict X = a.x;
  double* __restrict V = a.v;
  const double h = a.h, floor_z = a.floor_z;
  const bool gravity = a.gravity, floor = a.floor;
  const __m256i m3 = _mm256_setr_epi64x(-1, -1, -1, 0);
  const __m256d zero = _mm256_setzero_pd();
  const __m256d hv = _mm256_set1_pd(a.h);
  const __m256d hg = _mm256_setr_pd(a.hg[0], a.hg[1], a.hg[2], 0.0);
  for (Index i = i0; i < i1; ++i) {
    __m256d f = zero;
    for (Index k = off[i], ke = aend[i]; k < ke; ++k) {
      f = _mm256_add_pd(f, _mm256_loadu_pd(F + 4 * static_cast<std::size_t>(adj[k])));
    }
    for (Index k = aend[i], ke = off[i + 1]; k < ke; ++k) {
      f = _mm256_sub_pd(f, _mm256_loadu_pd(F + 4 * static_cast<std::size_t>(adj[k])));
    }
    const std::size_t o = 3 * static_cast<std::size_t>(i);
    if (ext) {
      f = _mm256_add_pd(f, _mm256_maskload_pd(ext + o, m3));
      _mm256_maskstore_pd(ext + o, m3, zero);
    }
    __m256d v = _mm256_maskload_pd(V + o, m3);
    const bool free = free_dof[i] != 0.0;
    if (free) {
      if (com && com[body_of_mass[i]]) {
        v = _mm256_add_pd(v, _mm256_maskload_pd(drive_dv + 3 * static_cast<std::size_t>(body_of_mass[i]), m3));
      }
      v = _mm256_add_pd(v, _mm256_mul_pd(_mm256_set1_pd(h * inv_mass[i]), f));
      if (gravity) v = _mm256_add_pd(v, hg);
    }
    __m256d p = _mm256_add_pd(_mm256_maskload_pd(X + o, m3), _mm256_mul_pd(hv, v));
    if (floor && free) {
      alignas(32) double pv[4];
      _mm256_store_pd(pv, p);
      if (pv[2] < floor_z) {
        alignas(32) double vv[4];
        _mm256_store_pd(vv, v);
        pv[2] = floor_z;
        if (vv[2] < 0.0) vv[2] = -vv[2];
        ++out.floor_hits;
        p = _mm256_load_pd(pv);
        v = _mm256_load_pd(vv);
      }
    }
    _mm256_maskstore_pd(V + o, m3, v);
    _mm256_maskstore_pd(X + o, m3, p);
    const Index blk = mass_block[i];
    if (blk != ~Index{0}) {
      double* bb = block_bounds + 8 * static_cast<std::size_t>(blk);
      const __m256d d = _mm256_sub_pd(p, _mm256_maskload_pd(list_position + o, m3));
      _mm256_storeu_pd(bb, _mm256_min_pd(_mm256_loadu_pd(bb), d));
      _mm256_storeu_pd(bb + 4, _mm256_max_pd(_mm256_loadu_pd(bb + 4), d));
    }
  }
}
#else
void mass_kernel_avx2(const MassKernelArgs& a, Index i0, Index i1, MassKernelOut& out) {
  mass_kernel_scalar(a, i0, i1, out);
}
#endif

}  // namespace kudaku::core
