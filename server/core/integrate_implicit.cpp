// Linearized implicit Euler over the whole step (docs/model.md, "One step", implicit):
//   (M - h df/dv - h^2 df/dx) dv = h (f + h df/dx v)
// Each spring adds the block (h gamma + h^2 k_t) u u^T + h^2 (f_el / l)(I - u u^T) (the geometric
// term only in tension, where it keeps the matrix positive definite); a tool coupling adds
// (h c + h^2 k) I to its handle mass. Solved matrix-free by conjugate gradients with a block-Jacobi
// (3 x 3) preconditioner, warm-started from the last step's dv, stopped at a relative residual of
// solver.tolerance or after solver.max_iterations; then each free body's mean residual is removed
// (A acts as M on a rigid translation) so linear momentum is kept to rounding.
//
// Every product A p is a spring pass (each spring's B_s (p_a - p_b), on its own) and a mass pass
// (each mass sums its springs in adjacency order); the dot products are summed per mass chunk and
// the chunks in order, so the result does not depend on the thread count.
#include <algorithm>
#include <cmath>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/phases.hpp"

namespace kudaku::core {

namespace {

// z = M r for the symmetric 3x3 M stored as xx, xy, xz, yy, yz, zz.
inline void sym_apply(const std::array<double, 6>& M, const double* r, double* z) {
  z[0] = M[0] * r[0] + M[1] * r[1] + M[2] * r[2];
  z[1] = M[1] * r[0] + M[3] * r[1] + M[4] * r[2];
  z[2] = M[2] * r[0] + M[4] * r[1] + M[5] * r[2];
}
// The inverse of a symmetric positive definite 3x3 matrix (adjugate over determinant).
inline std::array<double, 6> sym_inverse(const std::array<double, 6>& A) {
  const double a = A[0], b = A[1], c = A[2], d = A[3], e = A[4], g = A[5];
  const double c00 = d * g - e * e, c01 = c * e - b * g, c02 = b * e - c * d;
  const double det = a * c00 + b * c01 + c * c02;
  const double s = 1.0 / det;
  return {s * c00, s * c01, s * c02, s * (a * g - c * c), s * (b * c - a * e), s * (a * d - b * b)};
}

// The CG's vector updates over [o0, o1) of the flat arrays, two doubles at a time. Each sum is
// kept in two lanes, even and odd entries, added at the end: a fixed order, the same with or
// without SSE2.   p = z + b p; q = w + b q; returns p . q
inline double axpby_dot(const double* __restrict z, const double* __restrict w, double b,
                        double* __restrict p, double* __restrict q, std::size_t o0, std::size_t o1) {
  std::size_t o = o0;
  double s0 = 0.0, s1 = 0.0;
#if defined(__SSE2__)
  const __m128d bb = _mm_set1_pd(b);
  __m128d acc = _mm_setzero_pd();
  for (; o + 2 <= o1; o += 2) {
    const __m128d pv = _mm_add_pd(_mm_loadu_pd(z + o), _mm_mul_pd(bb, _mm_loadu_pd(p + o)));
    const __m128d qv = _mm_add_pd(_mm_loadu_pd(w + o), _mm_mul_pd(bb, _mm_loadu_pd(q + o)));
    _mm_storeu_pd(p + o, pv);
    _mm_storeu_pd(q + o, qv);
    acc = _mm_add_pd(acc, _mm_mul_pd(pv, qv));
  }
  s0 = _mm_cvtsd_f64(acc);
  s1 = _mm_cvtsd_f64(_mm_unpackhi_pd(acc, acc));
#else
  for (; o + 2 <= o1; o += 2) {
    p[o] = z[o] + b * p[o];
    p[o + 1] = z[o + 1] + b * p[o + 1];
    q[o] = w[o] + b * q[o];
    q[o + 1] = w[o + 1] + b * q[o + 1];
    s0 = s0 + p[o] * q[o];
    s1 = s1 + p[o + 1] * q[o + 1];
  }
#endif
  if (o < o1) {
    p[o] = z[o] + b * p[o];
    q[o] = w[o] + b * q[o];
    s0 = s0 + p[o] * q[o];
  }
  return s0 + s1;
}

//   x += a p; r -= a q; returns r . r
inline double update_xr(double a, const double* __restrict p, const double* __restrict q,
                        double* __restrict x, double* __restrict r, std::size_t o0, std::size_t o1) {
  std::size_t o = o0;
  double s0 = 0.0, s1 = 0.0;
#if defined(__SSE2__)
  const __m128d aa = _mm_set1_pd(a);
  __m128d acc = _mm_setzero_pd();
  for (; o + 2 <= o1; o += 2) {
    _mm_storeu_pd(x + o, _mm_add_pd(_mm_loadu_pd(x + o), _mm_mul_pd(aa, _mm_loadu_pd(p + o))));
    const __m128d rv = _mm_sub_pd(_mm_loadu_pd(r + o), _mm_mul_pd(aa, _mm_loadu_pd(q + o)));
    _mm_storeu_pd(r + o, rv);
    acc = _mm_add_pd(acc, _mm_mul_pd(rv, rv));
  }
  s0 = _mm_cvtsd_f64(acc);
  s1 = _mm_cvtsd_f64(_mm_unpackhi_pd(acc, acc));
#else
  for (; o + 2 <= o1; o += 2) {
    x[o] += a * p[o];
    x[o + 1] += a * p[o + 1];
    r[o] -= a * q[o];
    r[o + 1] -= a * q[o + 1];
    s0 = s0 + r[o] * r[o];
    s1 = s1 + r[o + 1] * r[o + 1];
  }
#endif
  if (o < o1) {
    x[o] += a * p[o];
    r[o] -= a * q[o];
    s0 = s0 + r[o] * r[o];
  }
  return s0 + s1;
}

// The spring term of A p for every spring: B_s (p_a - p_b) into spring_f*; then the tool contact
// springs' terms into ext_force (calling thread).
void spring_products(StepContext& c, const double* P) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  c.parallel.ranges(m.spring_count(), [&](Index b, Index e, int) {
    for (Index s = b; s < e; ++s) {
      const Scratch::Block& B = w.spring_block[s];
      const std::size_t ia = 3 * static_cast<std::size_t>(m.spring_a[s]);
      const std::size_t ib = 3 * static_cast<std::size_t>(m.spring_b[s]);
      const double dx = P[ia] - P[ib], dy = P[ia + 1] - P[ib + 1], dz = P[ia + 2] - P[ib + 2];
      const double q = B.alpha * ((B.ux * dx + B.uy * dy) + B.uz * dz);
      double* t = w.spring_force.data() + 4 * static_cast<std::size_t>(s);
      t[0] = q * B.ux + B.beta * dx;
      t[1] = q * B.uy + B.beta * dy;
      t[2] = q * B.uz + B.beta * dz;
    }
  });
  for (std::size_t k = 0; k < w.tool_spring_count; ++k) {
    const Scratch::Block& B = w.tool_spring_block[k];
    if (B.alpha == 0.0) continue;
    const ContactPair& p = w.tool_springs[k];
    const std::size_t ia = 3 * static_cast<std::size_t>(p.a), ib = 3 * static_cast<std::size_t>(p.b);
    const double q = B.alpha * ((B.ux * (P[ia] - P[ib]) + B.uy * (P[ia + 1] - P[ib + 1])) + B.uz * (P[ia + 2] - P[ib + 2]));
    const Vec3 t(q * B.ux, q * B.uy, q * B.uz);
    w.ext_force[p.a] += t;
    w.ext_force[p.b] -= t;
    w.ext_used = true;
  }
}

// Row i of A p: M_i p_i + the spring terms in adjacency order + the tool terms; zero for a held
// mass (a Dirichlet row).
inline void product_row(const Model& m, Scratch& w, Index i, const double* P, double* W, bool ext) {
  const std::size_t o = 3 * static_cast<std::size_t>(i);
  const double mi = w.diag_mass[i];
  double wx = mi * P[o], wy = mi * P[o + 1], wz = mi * P[o + 2];
  const double* T = w.spring_force.data();
  for (Index k = m.adj_offset[i]; k < m.adj_a_end[i]; ++k) {
    const double* t = T + 4 * static_cast<std::size_t>(m.adj_spring[k]);
    wx += t[0];
    wy += t[1];
    wz += t[2];
  }
  for (Index k = m.adj_a_end[i]; k < m.adj_offset[i + 1]; ++k) {
    const double* t = T + 4 * static_cast<std::size_t>(m.adj_spring[k]);
    wx -= t[0];
    wy -= t[1];
    wz -= t[2];
  }
  if (ext) {
    Vec3& e = w.ext_force[i];
    wx += e.x();
    wy += e.y();
    wz += e.z();
    e.setZero();
  }
  const double f = w.free_dof[i];
  W[o] = f * wx;
  W[o + 1] = f * wy;
  W[o + 2] = f * wz;
}

}  // namespace

// Forces at the start of the step, the right-hand side h (f + h df/dx v), the blocks of A and the
// preconditioner's inverse blocks; dv starts from the warm start.
void assemble_implicit(StepContext& c) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  State& st = c.state;
  const double h = m.dt_s;
  const double* x = st.position_m.data()->data();
  const double* v = st.velocity_m_per_s.data()->data();
  c.parallel.ranges(m.spring_count(), [&](Index b, Index e, int) {
    for (Index s = b; s < e; ++s) {
      Scratch::Block& B = w.spring_block[s];
      const std::size_t ia = 3 * static_cast<std::size_t>(m.spring_a[s]);
      const std::size_t ib = 3 * static_cast<std::size_t>(m.spring_b[s]);
      const double dx = x[ib] - x[ia], dy = x[ib + 1] - x[ia + 1], dz = x[ib + 2] - x[ia + 2];
      const double l = st.spring_connected[s] ? std::sqrt((dx * dx + dy * dy) + dz * dz) : 0.0;
      double* fs = w.spring_force.data() + 4 * static_cast<std::size_t>(s);
      if (!(l >= kMinSpringLength)) {  // broken, or no direction this step
        fs[0] = fs[1] = fs[2] = 0.0;
        w.spring_kx[s] = w.spring_ky[s] = w.spring_kz[s] = 0.0;
        B = Scratch::Block{0, 0, 0, 0, 0};
        continue;
      }
      const double inv_l = 1.0 / l;
      const Vec3 u(dx * inv_l, dy * inv_l, dz * inv_l);
      const Vec3 dvel(v[ib] - v[ia], v[ib + 1] - v[ia + 1], v[ib + 2] - v[ia + 2]);
      const double rate = u.dot(dvel);
      const SpringState ss{st.spring_yield_ratio[s], st.spring_plastic_m[s], true};
      const ElasticForce ef = elastic_force(m.spring_params[s], ss, l);
      double kt = ef.tangent_n_per_m;
      if (st.spring_loading[s] && rate > 0.0) kt = m.spring_params[s].k2;
      const double gamma = m.spring_gamma[s];
      const double tension = ef.tension_n + gamma * rate;
      // Stiffness: kt u u^T along the spring, plus the geometric term (f/l)(I - u u^T) across it
      // while in tension (dropped in compression, where it would make A indefinite).
      const double g = ef.tension_n > 0.0 ? ef.tension_n * inv_l : 0.0;
      const Vec3 kv = (h * h) * (((kt - g) * rate) * u + g * dvel);  // h^2 (df_a/dx_b)(v_b - v_a)
      fs[0] = tension * u.x();
      fs[1] = tension * u.y();
      fs[2] = tension * u.z();
      w.spring_kx[s] = kv.x();
      w.spring_ky[s] = kv.y();
      w.spring_kz[s] = kv.z();
      B = Scratch::Block{u.x(), u.y(), u.z(), h * gamma + h * h * (kt - g), h * h * g};
    }
  });
  tool_forces_implicit(c);
  const bool ext = w.ext_used;
  const Vec3 grav = m.gravity_m_per_s2;
  c.parallel.ranges(m.mass_count(), [&](Index b, Index e, int) {
    for (Index i = b; i < e; ++i) {
      Vec3 f = m.mass_kg[i] * grav, r = Vec3::Zero();
      const double dm = w.diag_mass[i];
      std::array<double, 6> P{dm, 0.0, 0.0, dm, 0.0, dm};
      auto add_block = [&P](const Scratch::Block& B) {
        const double ax = B.alpha * B.ux, ay = B.alpha * B.uy, az = B.alpha * B.uz;
        P[0] += ax * B.ux + B.beta;
        P[1] += ax * B.uy;
        P[2] += ax * B.uz;
        P[3] += ay * B.uy + B.beta;
        P[4] += ay * B.uz;
        P[5] += az * B.uz + B.beta;
      };
      for (Index k = m.adj_offset[i]; k < m.adj_a_end[i]; ++k) {
        const Index s = m.adj_spring[k];
        const double* fs = w.spring_force.data() + 4 * static_cast<std::size_t>(s);
        f += Vec3(fs[0], fs[1], fs[2]);
        r += Vec3(w.spring_kx[s], w.spring_ky[s], w.spring_kz[s]);
        add_block(w.spring_block[s]);
      }
      for (Index k = m.adj_a_end[i]; k < m.adj_offset[i + 1]; ++k) {
        const Index s = m.adj_spring[k];
        const double* fs = w.spring_force.data() + 4 * static_cast<std::size_t>(s);
        f -= Vec3(fs[0], fs[1], fs[2]);
        r -= Vec3(w.spring_kx[s], w.spring_ky[s], w.spring_kz[s]);
        add_block(w.spring_block[s]);
      }
      if (ext) {
        f += w.ext_force[i];
        r += w.ext_rhs[i];
        for (std::size_t j = 0; j < 6; ++j) P[j] += w.ext_precond[i][j];
        w.ext_force[i].setZero();
        w.ext_rhs[i].setZero();
        w.ext_precond[i] = std::array<double, 6>{};
      }
      const double free = w.free_dof[i];
      w.force[i] = f;
      w.rhs[i] = free * (r + h * f);
      w.precond[i] = free == 0.0 ? std::array<double, 6>{} : sym_inverse(P);
      w.dv[i] = free * st.solver_warm_start[i];
    }
  });
  w.ext_used = false;
}

void solve_implicit(StepContext& c) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  const Index n = m.mass_count();
  const Index C = w.chunk_masses;
  double* W = w.w.data()->data();
  double* X = w.dv.data()->data();
  double* R = w.r.data()->data();
  double* Z = w.z.data()->data();
  double* Pp = w.p.data()->data();
  double* AP = w.ap.data()->data();
  const double* Bv = w.rhs.data()->data();

  // r = b - A x0, z = M^-1 r.
  spring_products(c, X);
  bool ext = w.ext_used;
  c.parallel.chunks(w.mass_chunks, [&](Index ch) {
    const Index m0 = ch * C, m1 = std::min(n, m0 + C);
    double rz = 0, rr = 0, bb = 0;
    for (Index i = m0; i < m1; ++i) {
      product_row(m, w, i, X, W, ext);
      const std::size_t o = 3 * static_cast<std::size_t>(i);
      R[o] = Bv[o] - W[o];
      R[o + 1] = Bv[o + 1] - W[o + 1];
      R[o + 2] = Bv[o + 2] - W[o + 2];
      sym_apply(w.precond[i], R + o, Z + o);
      rz += R[o] * Z[o] + R[o + 1] * Z[o + 1] + R[o + 2] * Z[o + 2];
      rr += R[o] * R[o] + R[o + 1] * R[o + 1] + R[o + 2] * R[o + 2];
      bb += Bv[o] * Bv[o] + Bv[o + 1] * Bv[o + 1] + Bv[o + 2] * Bv[o + 2];
    }
    w.partial[ch] = Scratch::Partial{rz, rr, bb};
  });
  w.ext_used = false;
  double rz = 0, rr = 0, bnorm2 = 0;
  for (Index ch = 0; ch < w.mass_chunks; ++ch) {
    rz += w.partial[ch].s0;
    rr += w.partial[ch].s1;
    bnorm2 += w.partial[ch].s2;
  }
  // An absolute floor: a residual momentum of 1e-15 kg m/s per mass is far below anything the
  // step resolves, and stops CG from chasing rounding when the right-hand side is near zero.
  const double abs_floor2 = 1e-30 * static_cast<double>(n);
  const double tol2 = std::max(m.solver.tolerance * m.solver.tolerance * bnorm2, abs_floor2);

  int it = 0;
  double beta = 0.0;
  while (it < m.solver.max_iterations && rr > tol2) {
    // w = A z; p = z + beta p; A p = w + beta A p (so a product needs only z); p . Ap.
    spring_products(c, Z);
    ext = w.ext_used;
    const bool first = it == 0;
    c.parallel.chunks(w.mass_chunks, [&](Index ch) {
      const Index m0 = ch * C, m1 = std::min(n, m0 + C);
      for (Index i = m0; i < m1; ++i) product_row(m, w, i, Z, W, ext);
      const std::size_t o0 = 3 * static_cast<std::size_t>(m0), o1 = 3 * static_cast<std::size_t>(m1);
      if (first) {  // p holds no direction yet: p = z
        std::fill(Pp + o0, Pp + o1, 0.0);
        std::fill(AP + o0, AP + o1, 0.0);
      }
      w.partial[ch].s0 = axpby_dot(Z, W, first ? 0.0 : beta, Pp, AP, o0, o1);
    });
    w.ext_used = false;
    double pap = 0;
    for (Index ch = 0; ch < w.mass_chunks; ++ch) pap += w.partial[ch].s0;
    if (!(pap > 0.0)) break;
    const double alpha = rz / pap;
    // x += alpha p; r -= alpha A p; z = M^-1 r.
    c.parallel.chunks(w.mass_chunks, [&](Index ch) {
      const Index m0 = ch * C, m1 = std::min(n, m0 + C);
      const double rrc = update_xr(alpha, Pp, AP, X, R, 3 * static_cast<std::size_t>(m0),
                                   3 * static_cast<std::size_t>(m1));
      double rzc = 0;
      for (Index i = m0; i < m1; ++i) {
        const std::size_t o = 3 * static_cast<std::size_t>(i);
        sym_apply(w.precond[i], R + o, Z + o);
        rzc += R[o] * Z[o] + R[o + 1] * Z[o + 1] + R[o + 2] * Z[o + 2];
      }
      w.partial[ch].s0 = rzc;
      w.partial[ch].s1 = rrc;
    });
    double rz_new = 0;
    rr = 0;
    for (Index ch = 0; ch < w.mass_chunks; ++ch) {
      rz_new += w.partial[ch].s0;
      rr += w.partial[ch].s1;
    }
    beta = rz_new / rz;
    rz = rz_new;
    ++it;
  }
  c.profile.cg_iterations = it;
  c.profile.cg_relative_residual = bnorm2 > 0.0 ? std::sqrt(rr / bnorm2) : 0.0;

  // Each free body's mean residual, per (chunk, body) segment, summed in segment order. With a
  // drive or a tool coupling A no longer acts as M on a translation; the drive or the coupling
  // sets the momentum anyway. The correction is applied in integrate_implicit.
  c.parallel.chunks(w.mass_chunks, [&](Index ch) {
    for (Index g = w.segment_offset[ch]; g < w.segment_offset[ch + 1]; ++g) {
      const Scratch::Segment& seg = w.segments[g];
      Vec3 rsum = Vec3::Zero();
      double msum = 0.0;
      if (!w.body_held[seg.body]) {
        for (Index i = seg.begin; i < seg.end; ++i) {
          rsum += w.r[i];
          msum += m.mass_kg[i];
        }
      }
      w.segment_rsum[g] = rsum;
      w.segment_msum[g] = msum;
    }
  });
  std::fill(w.body_correction.begin(), w.body_correction.end(), Vec3::Zero());
  std::fill(w.body_corrected.begin(), w.body_corrected.end(), 0);
  std::size_t g = 0;
  for (std::size_t bi = 0; bi < m.bodies.size(); ++bi) {
    Vec3 rsum = Vec3::Zero();
    double msum = 0.0;
    for (; g < w.segments.size() && w.segments[g].body == bi; ++g) {
      rsum += w.segment_rsum[g];
      msum += w.segment_msum[g];
    }
    if (w.body_held[bi] || msum <= 0.0) continue;
    w.body_correction[bi] = rsum / msum;
    w.body_corrected[bi] = 1;
  }
}

// The momentum correction, v += dv, x += h v (the new velocity moves the masses), and the floor.
void integrate_implicit(StepContext& c) {
  const Model& m = c.model;
  Scratch& w = c.scratch;
  State& st = c.state;
  const double h = m.dt_s;
  const bool floor = m.floor.enabled;
  const double zf = m.floor.height_m;
  for (Scratch::RangeCount& rc : w.range_count) rc = Scratch::RangeCount{};
  c.parallel.ranges(m.mass_count(), [&](Index b, Index e, int t) {
    Index hits = 0;
    Scratch::RangeCount& rc = w.range_count[static_cast<std::size_t>(t)];
    for (Index i = b; i < e; ++i) {
      const Index body = m.body_of_mass[i];
      if (w.body_corrected[body]) w.dv[i] += w.body_correction[body];
      Vec3& v = st.velocity_m_per_s[i];
      Vec3& x = st.position_m[i];
      v += w.dv[i];
      x += h * v;
      st.solver_warm_start[i] = w.dv[i];
      if (floor && x.z() < zf && w.free_dof[i] != 0.0) {
        x.z() = zf;
        if (v.z() < 0.0) v.z() = -v.z();
        ++hits;
      }
      const Index blk = w.live().mass_block[i];
      if (blk != Scratch::kNoMass) {
        double* bb = w.thread_bounds[static_cast<std::size_t>(t)].data() + 8 * static_cast<std::size_t>(blk);
        for (int j = 0; j < 3; ++j) {
          const double d = x[j] - w.live().list_position[i][j];
          bb[j] = std::min(bb[j], d);
          bb[4 + j] = std::max(bb[4 + j], d);
        }
      }
    }
    rc.floor = hits;
  });
  for (const Scratch::RangeCount& rc : w.range_count) c.profile.floor_contacts += rc.floor;
  merge_displacements(w);
}

}  // namespace kudaku::core
