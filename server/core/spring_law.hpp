// The elasto-visco-plastic spring law of MODEL.md, eqs. (1)-(3), as pure inline functions (they
// run for every spring in every step).
//
// Conventions (docs/model.md, "Spring law"): f is the spring's tension, positive when the spring
// pulls its two masses together. The branch of a length l is decided on lengths, l against y_p L
// and b_p L (the ratio r = l / L is formed only when a spring hardens: y_p := r), so that the
// every-substep kernel needs no division for it (core/spring_kernel.cpp, the same operations). The dashpot always opposes the rate of length change, so
// f = f_elastic + gamma * dl/dt. Only tension yields or breaks; compression is elastic with k1.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

namespace kudaku::core {

/// Constant parameters of one spring.
struct SpringParams {
  double rest_m;        ///< natural length L [m]
  double k1;            ///< [N/m]
  double k2;            ///< [N/m]
  double break_ratio;   ///< b_p
};

/// Mutable state of one spring.
struct SpringState {
  double yield_ratio;   ///< current y_p (starts at the material's y_p, rises as the spring hardens)
  double plastic_m;     ///< plastic length l_c [m] (starts at 0)
  bool connected;       ///< eta: false once broken, for good
};

enum class SpringRegime : std::uint8_t { kElastic = 0, kPlastic = 1, kBroken = 2 };

struct ElasticForce {
  double tension_n;
  double tangent_n_per_m;
  SpringRegime regime;
};

/// Elastic (rate-independent) part of the tension at length l, with its regime and tangent
/// stiffness df/dl: eq. (1) for l/L <= y_p, eq. (2) for y_p < l/L < b_p, eq. (3) beyond.
inline ElasticForce elastic_force(const SpringParams& p, const SpringState& s, double length_m) {
  if (!s.connected) return {0.0, 0.0, SpringRegime::kBroken};
  const double L = p.rest_m;
  if (length_m <= s.yield_ratio * L) {
    // Eq. (1), also unloading after a yield: back along k1, offset by the plastic length.
    return {p.k1 * (length_m - L - s.plastic_m), p.k1, SpringRegime::kElastic};
  }
  if (length_m < p.break_ratio * L) {
    // Eq. (2): the force reached at the yield point, then k2 beyond it.
    const double at_yield = p.k1 * ((s.yield_ratio - 1.0) * L - s.plastic_m);
    return {at_yield + p.k2 * (length_m - s.yield_ratio * L), p.k2, SpringRegime::kPlastic};
  }
  // Eq. (3): broken springs carry nothing (the state is updated by update_spring_state).
  return {0.0, 0.0, SpringRegime::kBroken};
}

/// Full tension including the dashpot: f_elastic + gamma * dl/dt (zero once broken).
inline double spring_tension(const SpringParams& p, const SpringState& s, double gamma,
                             double length_m, double rate_m_per_s) {
  const ElasticForce e = elastic_force(p, s, length_m);
  if (e.regime == SpringRegime::kBroken) return 0.0;
  return e.tension_n + gamma * rate_m_per_s;
}

/// Stored elastic energy at length l: the integral of the elastic tension from the unloaded
/// length L + l_c (zero once broken).
inline double spring_energy(const SpringParams& p, const SpringState& s, double length_m) {
  if (!s.connected) return 0.0;
  const double L = p.rest_m;
  const double yield_len = s.yield_ratio * L;
  if (length_m <= yield_len) {
    const double e = length_m - L - s.plastic_m;
    return 0.5 * p.k1 * e * e;
  }
  // Plastic branch: the energy at the yield point plus the work along k2. (Beyond b_p this is the
  // same branch continued; a state after update_spring_state never sits there.)
  const double ey = (s.yield_ratio - 1.0) * L - s.plastic_m;
  const double fy = p.k1 * ey;
  const double d = length_m - yield_len;
  return 0.5 * p.k1 * ey * ey + fy * d + 0.5 * p.k2 * d * d;
}

enum class SpringEvent : std::uint8_t { kNone = 0, kYielded = 1, kBroke = 2 };

/// The yield ratio a spring hardened at length l takes: l / L, rounded up by one unit in the last
/// place when (l / L) L < l, so that y_p L >= l and the spring is in its elastic branch at l (a
/// second mapping at the same length changes nothing).
inline double hardened_yield_ratio(double length_m, double rest_m) {
  double y = length_m / rest_m;
  if (y * rest_m < length_m) y = std::nextafter(y, std::numeric_limits<double>::infinity());
  return y;
}

/// Return mapping after a step, at the new length l: a spring at or beyond b_p breaks; one in the
/// plastic range hardens (y_p := l/L, l_c := l - L - f_elastic/k1, so that unloading runs back
/// along k1 from the point reached). Nothing changes in the elastic range.
inline SpringEvent update_spring_state(const SpringParams& p, SpringState& s, double length_m) {
  if (!s.connected) return SpringEvent::kNone;
  const double L = p.rest_m;
  if (length_m >= p.break_ratio * L) {
    s.connected = false;
    return SpringEvent::kBroke;
  }
  if (length_m > s.yield_ratio * L) {
    // l_c from the elastic part only, so the plastic set does not depend on the speed at that
    // instant (docs/model.md, ambiguity 2).
    const double at_yield = p.k1 * ((s.yield_ratio - 1.0) * L - s.plastic_m);
    const double f = at_yield + p.k2 * (length_m - s.yield_ratio * L);
    s.yield_ratio = hardened_yield_ratio(length_m, L);
    s.plastic_m = length_m - L - f / p.k1;
    return SpringEvent::kYielded;
  }
  return SpringEvent::kNone;
}

}  // namespace kudaku::core
