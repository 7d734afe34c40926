#include "core/spring_kernel.hpp"

#include <cmath>
#include <cstring>
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define KUDAKU_X86 1
#endif

namespace kudaku::core {

namespace {
constexpr double kMinLength = 1e-12;  // as kMinSpringLength (core/phases.hpp)
}

// One spring; every operation written out in the order the AVX2 kernel performs it.
static inline void spring_one(const SpringKernelArgs& k, Index s, SpringKernelCounts& n,
                              Index* breaks_out) {
  double* F = k.force + 4 * static_cast<std::size_t>(s);
  if (!k.connected[s]) {
    F[0] = F[1] = F[2] = F[3] = 0.0;
    return;
  }
  const std::size_t ia = 3 * static_cast<std::size_t>(k.spring_a[s]);
  const std::size_t ib = 3 * static_cast<std::size_t>(k.spring_b[s]);
  const double dx = k.x[ib] - k.x[ia], dy = k.x[ib + 1] - k.x[ia + 1], dz = k.x[ib + 2] - k.x[ia + 2];
  const double l = std::sqrt((dx * dx + dy * dy) + dz * dz);
  const SpringParams& p = k.uniform_params ? *k.uniform_params : k.params[s];
  if (l >= p.break_ratio * p.rest_m) {
    k.connected[s] = 0;
    breaks_out[n.breaks++] = s;
    F[0] = F[1] = F[2] = F[3] = 0.0;
    return;
  }
  double y = k.yield_ratio[s], c = k.plastic_m[s];
  if (l > y * p.rest_m) {
    const double fel = p.k1 * ((y - 1.0) * p.rest_m - c) + p.k2 * (l - y * p.rest_m);
    c = (l - p.rest_m) - fel / p.k1;
    y = hardened_yield_ratio(l, p.rest_m);
    k.yield_ratio[s] = y;
    k.plastic_m[s] = c;
    ++n.yields;
  }
  if (!(l >= kMinLength)) {
    F[0] = F[1] = F[2] = F[3] = 0.0;
    return;
  }
  const double inv = 1.0 / l;
  const double ux = dx * inv, uy = dy * inv, uz = dz * inv;
  const double vx = k.v[ib] - k.v[ia], vy = k.v[ib + 1] - k.v[ia + 1], vz = k.v[ib + 2] - k.v[ia + 2];
  const double rate = (ux * vx + uy * vy) + uz * vz;
  const double f = p.k1 * ((l - p.rest_m) - c) + (k.uniform_params ? k.uniform_gamma : k.gamma[s]) * rate;
  F[0] = f * ux;
  F[1] = f * uy;
  F[2] = f * uz;
  F[3] = 0.0;
}

SpringKernelCounts spring_kernel_scalar(const SpringKernelArgs& k, Index s0, Index s1,
                                        Index* breaks_out) {
  SpringKernelCounts n;
  for (Index s = s0; s < s1; ++s) spring_one(k, s, n, breaks_out);
  return n;
}

#if KUDAKU_X86
bool cpu_has_avx2() { return __builtin_cpu_supports("avx2"); }

namespace {
// Rows r0..r3 of (x, y, z, -) to the columns X, Y, Z.
__attribute__((target("avx2"))) inline void transpose3(__m256d r0, __m256d r1, __m256d r2,
                                                       __m256d r3, __m256d& X, __m256d& Y,
                                                       __m256d& Z) {
  const __m256d t0 = _mm256_unpacklo_pd(r0, r1), t1 = _mm256_unpackhi_pd(r0, r1);
  const __m256d t2 = _mm256_unpacklo_pd(r2, r3), t3 = _mm256_unpackhi_pd(r2, r3);
  X = _mm256_permute2f128_pd(t0, t2, 0x20);
  Y = _mm256_permute2f128_pd(t1, t3, 0x20);
  Z = _mm256_permute2f128_pd(t0, t2, 0x31);
}
__attribute__((target("avx2"))) inline void transpose4(__m256d r0, __m256d r1, __m256d r2,
                                                       __m256d r3, __m256d& A, __m256d& B,
                                                       __m256d& C, __m256d& D) {
  const __m256d t0 = _mm256_unpacklo_pd(r0, r1), t1 = _mm256_unpackhi_pd(r0, r1);
  const __m256d t2 = _mm256_unpacklo_pd(r2, r3), t3 = _mm256_unpackhi_pd(r2, r3);
  A = _mm256_permute2f128_pd(t0, t2, 0x20);
  B = _mm256_permute2f128_pd(t1, t3, 0x20);
  C = _mm256_permute2f128_pd(t0, t2, 0x31);
  D = _mm256_permute2f128_pd(t1, t3, 0x31);
}
}  // namespace

// Four springs per iteration: the differences of the end points' positions and velocities are
// formed per spring (as 4-wide rows, the fourth lane unused and never read from memory: masked
// loads) and transposed to x, y, z columns; then every scalar operation of spring_one as a 4-wide
// one, branches as masks. A broken or unusable spring's lanes are masked to +0.0, as spring_one
// stores.
namespace {
template <bool kUniform>
__attribute__((target("avx2"))) SpringKernelCounts spring_kernel_avx2_impl(const SpringKernelArgs& k,
                                                                            Index s0, Index s1,
                                                                            Index* breaks_out) {
  static_assert(sizeof(SpringParams) == 4 * sizeof(double), "SpringParams must be 4 doubles");
  SpringKernelCounts n;
  const __m256i m3 = _mm256_setr_epi64x(-1, -1, -1, 0);
  const __m256d one = _mm256_set1_pd(1.0);
  const __m256d min_len = _mm256_set1_pd(kMinLength);
  const __m256d zero = _mm256_setzero_pd();
  // Local copies: the stores below cannot then make the compiler reload the arguments.
  const Index* __restrict sa = k.spring_a;
  const Index* __restrict sb = k.spring_b;
  // Null when one set of parameters is broadcast (k.uniform_params): no member access through it.
  const double* __restrict params = k.params != nullptr ? &k.params[0].rest_m : nullptr;
  const double* __restrict gamma = k.gamma;
  const double* __restrict x = k.x;
  const double* __restrict v = k.v;
  double* __restrict yield_ratio = k.yield_ratio;
  double* __restrict plastic = k.plastic_m;
  std::uint8_t* __restrict connected = k.connected;
  double* __restrict force = k.force;
  const SpringParams up = kUniform ? *k.uniform_params : SpringParams{};
  const __m256d U_REST = _mm256_set1_pd(up.rest_m), U_K1 = _mm256_set1_pd(up.k1),
                U_K2 = _mm256_set1_pd(up.k2), U_BP = _mm256_set1_pd(up.break_ratio),
                U_G = _mm256_set1_pd(kUniform ? k.uniform_gamma : 0.0);
  Index s = s0;
  for (; s + 4 <= s1; s += 4) {
    std::uint32_t cw;
    std::memcpy(&cw, connected + s, sizeof cw);
    double* out = force + 4 * static_cast<std::size_t>(s);
    if (cw == 0) {
      for (int j = 0; j < 4; ++j) _mm256_storeu_pd(out + 4 * j, zero);
      continue;
    }
    const __m256d conn = _mm256_castsi256_pd(_mm256_cmpgt_epi64(
        _mm256_cvtepu8_epi64(_mm_cvtsi32_si128(static_cast<int>(cw))), _mm256_setzero_si256()));
    const std::size_t a0 = 3 * static_cast<std::size_t>(sa[s]), a1 = 3 * static_cast<std::size_t>(sa[s + 1]),
                      a2 = 3 * static_cast<std::size_t>(sa[s + 2]), a3 = 3 * static_cast<std::size_t>(sa[s + 3]);
    const std::size_t b0 = 3 * static_cast<std::size_t>(sb[s]), b1 = 3 * static_cast<std::size_t>(sb[s + 1]),
                      b2 = 3 * static_cast<std::size_t>(sb[s + 2]), b3 = 3 * static_cast<std::size_t>(sb[s + 3]);
    __m256d DX, DY, DZ, VX, VY, VZ;
    transpose3(_mm256_sub_pd(_mm256_maskload_pd(x + b0, m3), _mm256_maskload_pd(x + a0, m3)),
               _mm256_sub_pd(_mm256_maskload_pd(x + b1, m3), _mm256_maskload_pd(x + a1, m3)),
               _mm256_sub_pd(_mm256_maskload_pd(x + b2, m3), _mm256_maskload_pd(x + a2, m3)),
               _mm256_sub_pd(_mm256_maskload_pd(x + b3, m3), _mm256_maskload_pd(x + a3, m3)), DX,
               DY, DZ);
    transpose3(_mm256_sub_pd(_mm256_maskload_pd(v + b0, m3), _mm256_maskload_pd(v + a0, m3)),
               _mm256_sub_pd(_mm256_maskload_pd(v + b1, m3), _mm256_maskload_pd(v + a1, m3)),
               _mm256_sub_pd(_mm256_maskload_pd(v + b2, m3), _mm256_maskload_pd(v + a2, m3)),
               _mm256_sub_pd(_mm256_maskload_pd(v + b3, m3), _mm256_maskload_pd(v + a3, m3)), VX,
               VY, VZ);
    __m256d REST, K1, K2, BP, G;
    if constexpr (kUniform) {
      REST = U_REST;
      K1 = U_K1;
      K2 = U_K2;
      BP = U_BP;
      G = U_G;
    } else {
      const double* pp = params + 4 * static_cast<std::size_t>(s);
      transpose4(_mm256_loadu_pd(pp), _mm256_loadu_pd(pp + 4), _mm256_loadu_pd(pp + 8),
                 _mm256_loadu_pd(pp + 12), REST, K1, K2, BP);
      G = _mm256_loadu_pd(gamma + s);
    }
    __m256d Y = _mm256_loadu_pd(yield_ratio + s);
    __m256d C = _mm256_loadu_pd(plastic + s);

    const __m256d L =
        _mm256_sqrt_pd(_mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(DX, DX), _mm256_mul_pd(DY, DY)),
                                     _mm256_mul_pd(DZ, DZ)));
    const __m256d brk = _mm256_and_pd(conn, _mm256_cmp_pd(L, _mm256_mul_pd(BP, REST), _CMP_GE_OQ));
    const __m256d live = _mm256_andnot_pd(brk, conn);
    const __m256d pl = _mm256_and_pd(live, _mm256_cmp_pd(L, _mm256_mul_pd(Y, REST), _CMP_GT_OQ));
    const int plm = _mm256_movemask_pd(pl);
    if (plm != 0) {
      const __m256d fel = _mm256_add_pd(
          _mm256_mul_pd(K1, _mm256_sub_pd(_mm256_mul_pd(_mm256_sub_pd(Y, one), REST), C)),
          _mm256_mul_pd(K2, _mm256_sub_pd(L, _mm256_mul_pd(Y, REST))));
      const __m256d cn = _mm256_sub_pd(_mm256_sub_pd(L, REST), _mm256_div_pd(fel, K1));
      C = _mm256_blendv_pd(C, cn, pl);
      // hardened_yield_ratio: L / REST, one unit in the last place up where it times REST < L.
      __m256d yn = _mm256_div_pd(L, REST);
      const __m256d up = _mm256_cmp_pd(_mm256_mul_pd(yn, REST), L, _CMP_LT_OQ);
      yn = _mm256_blendv_pd(yn, _mm256_castsi256_pd(_mm256_add_epi64(_mm256_castpd_si256(yn), _mm256_set1_epi64x(1))), up);
      Y = _mm256_blendv_pd(Y, yn, pl);
      _mm256_storeu_pd(yield_ratio + s, Y);
      _mm256_storeu_pd(plastic + s, C);
      n.yields += static_cast<Index>(__builtin_popcount(static_cast<unsigned>(plm)));
    }
    const __m256d ok = _mm256_and_pd(live, _mm256_cmp_pd(L, min_len, _CMP_GE_OQ));
    const __m256d inv = _mm256_div_pd(one, L);
    const __m256d UX = _mm256_mul_pd(DX, inv), UY = _mm256_mul_pd(DY, inv), UZ = _mm256_mul_pd(DZ, inv);
    const __m256d rate = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(UX, VX), _mm256_mul_pd(UY, VY)),
                                       _mm256_mul_pd(UZ, VZ));
    const __m256d F = _mm256_add_pd(_mm256_mul_pd(K1, _mm256_sub_pd(_mm256_sub_pd(L, REST), C)),
                                    _mm256_mul_pd(G, rate));
    // Back to one (x, y, z, 0) record per spring.
    __m256d R0, R1, R2, R3;
    transpose4(_mm256_and_pd(_mm256_mul_pd(F, UX), ok), _mm256_and_pd(_mm256_mul_pd(F, UY), ok),
               _mm256_and_pd(_mm256_mul_pd(F, UZ), ok), zero, R0, R1, R2, R3);
    _mm256_storeu_pd(out, R0);
    _mm256_storeu_pd(out + 4, R1);
    _mm256_storeu_pd(out + 8, R2);
    _mm256_storeu_pd(out + 12, R3);
    const int bm = _mm256_movemask_pd(brk);
    if (bm != 0) {
      for (int j = 0; j < 4; ++j) {
        if (bm & (1 << j)) {
          connected[s + static_cast<Index>(j)] = 0;
          breaks_out[n.breaks++] = s + static_cast<Index>(j);
        }
      }
    }
  }
  const SpringKernelCounts tail = spring_kernel_scalar(k, s, s1, breaks_out + n.breaks);
  n.breaks += tail.breaks;
  n.yields += tail.yields;
  return n;
}
}  // namespace

SpringKernelCounts spring_kernel_avx2(const SpringKernelArgs& k, Index s0, Index s1, Index* breaks_out) {
  return k.uniform_params ? spring_kernel_avx2_impl<true>(k, s0, s1, breaks_out)
                          : spring_kernel_avx2_impl<false>(k, s0, s1, breaks_out);
}
#else
bool cpu_has_avx2() { return false; }
SpringKernelCounts spring_kernel_avx2(const SpringKernelArgs& k, Index s0, Index s1,
                                      Index* breaks_out) {
  return spring_kernel_scalar(k, s0, s1, breaks_out);
}
#endif

}  // namespace kudaku::core
