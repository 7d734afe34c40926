// The search kernels of the contact list build (core/contact_kernel.hpp).
#include "core/contact_kernel.hpp"

#if defined(__SSE2__)
#include <immintrin.h>
#endif

namespace kudaku::core {

Index contact_hits_sse2(const double* __restrict X, const double* __restrict Y, const double* __restrict Z,
                        const ContactRuns& runs, double px, double py, double pz, double r2,
                        Index* __restrict hits) {
  Index nh = 0;
  for (int r = 0; r < 5; ++r) {
    const Index k1 = runs.end[r];
    Index k = runs.begin[r];
#if defined(__SSE2__)
    // Two entries at a time (SSE2, every x86-64): the same operations per lane as the scalar tail.
    const __m128d PX = _mm_set1_pd(px), PY = _mm_set1_pd(py), PZ = _mm_set1_pd(pz), R2 = _mm_set1_pd(r2);
    for (; k + 2 <= k1; k += 2) {
      const __m128d dx = _mm_sub_pd(_mm_loadu_pd(X + k), PX);
      const __m128d dy = _mm_sub_pd(_mm_loadu_pd(Y + k), PY);
      const __m128d dz = _mm_sub_pd(_mm_loadu_pd(Z + k), PZ);
      const __m128d d2 = _mm_add_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy)), _mm_mul_pd(dz, dz));
      const int m = _mm_movemask_pd(_mm_cmple_pd(d2, R2));
      hits[nh] = k;
      nh += static_cast<Index>(m & 1);
      hits[nh] = k + 1;
      nh += static_cast<Index>(m >> 1);
    }
#endif
    for (; k < k1; ++k) {
      const double dx = X[k] - px, dy = Y[k] - py, dz = Z[k] - pz;
      hits[nh] = k;
      nh += ((dx * dx + dy * dy) + dz * dz <= r2) ? 1 : 0;
    }
  }
  return nh;
}

#if defined(__SSE2__)
__attribute__((target("avx2"))) std::size_t contact_pairs_avx2(
    const double* __restrict X, const double* __restrict Y, const double* __restrict Z,
    const Index* __restrict smass, const ContactRuns& runs, Index i, double px, double py, double pz,
    double r2, IndexPair* __restrict out, std::size_t np, std::size_t cap) {
  const __m256d PX = _mm256_set1_pd(px), PY = _mm256_set1_pd(py), PZ = _mm256_set1_pd(pz), R2 = _mm256_set1_pd(r2);
  const __m256d lane = _mm256_set_pd(3.0, 2.0, 1.0, 0.0);
  for (int r = 0; r < 5; ++r) {
    const Index k1 = runs.end[r];
    const __m256d end = _mm256_set1_pd(static_cast<double>(k1));
    for (Index k = runs.begin[r]; k < k1; k += 4) {
      const __m256d dx = _mm256_sub_pd(_mm256_loadu_pd(X + k), PX);
      const __m256d dy = _mm256_sub_pd(_mm256_loadu_pd(Y + k), PY);
      const __m256d dz = _mm256_sub_pd(_mm256_loadu_pd(Z + k), PZ);
      const __m256d d2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), _mm256_mul_pd(dz, dz));
      const __m256d inside = _mm256_cmp_pd(_mm256_add_pd(_mm256_set1_pd(static_cast<double>(k)), lane), end, _CMP_LT_OQ);
      int m = _mm256_movemask_pd(_mm256_and_pd(_mm256_cmp_pd(d2, R2, _CMP_LE_OQ), inside));
      while (m != 0) {
        const int l = __builtin_ctz(static_cast<unsigned>(m));
        m &= m - 1;
        if (np >= cap) return cap + 1;
        out[np++] = ordered_pair(i, smass[k + static_cast<Index>(l)]);
      }
    }
  }
  return np;
}
#else
std::size_t contact_pairs_avx2(const double*, const double*, const double*, const Index*, const ContactRuns&,
                               Index, double, double, double, double, IndexPair*, std::size_t, std::size_t cap) {
  return cap + 1;  // never called: no AVX2 off x86-64
}
#endif

}  // namespace kudaku::core
