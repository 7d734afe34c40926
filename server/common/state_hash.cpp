#include "common/state_hash.hpp"

// The state struct is only complete with static linking declarations; it lives on the stack.
#define XXH_STATIC_LINKING_ONLY
#include <xxhash.h>

#include <cstdio>

namespace kudaku {

namespace {

template <typename T>
void update(XXH3_state_t* st, const std::vector<T>& v) {
  if (!v.empty()) XXH3_64bits_update(st, v.data(), v.size() * sizeof(T));
}

}  // namespace

std::uint64_t state_hash(const core::State& s) {
  // A streaming state on the stack: no allocation, so the 1 kHz loop may call it.
  XXH3_state_t st;
  XXH3_64bits_reset(&st);
  XXH3_64bits_update(&st, &s.tick, sizeof(s.tick));
  static_assert(sizeof(core::Vec3) == 3 * sizeof(double), "Vec3 must be packed");
  update(&st, s.position_m);
  update(&st, s.velocity_m_per_s);
  update(&st, s.spring_yield_ratio);
  update(&st, s.spring_plastic_m);
  update(&st, s.spring_connected);
  update(&st, s.spring_loading);
  return XXH3_64bits_digest(&st);
}

std::string hash_hex(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace kudaku
