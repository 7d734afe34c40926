#include "common/state_hash.hpp"

// The state struct is only complete with static linking declarations; it lives on the stack.
#define XXH_STATIC_LINKING_ONLY
#include <xxhash.h>

#include <cstdio>

namespace kudaku {

std::uint64_t state_hash(const core::State& s) {
  // A streaming state on the stack: no allocation, so the 1 kHz loop may call it. Every field of
  // core::KUDAKU_STATE_FIELDS, in list order: all that influences the next step.
  XXH3_state_t st;
  XXH3_64bits_reset(&st);
  core::for_each_state_field(s, [&st](const core::StateField&, const auto& value) {
    const auto bytes = core::state_field_bytes(value);
    if (!bytes.empty()) XXH3_64bits_update(&st, bytes.data(), bytes.size());
  });
  return XXH3_64bits_digest(&st);
}

std::string hash_hex(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace kudaku
