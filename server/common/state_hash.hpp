// A 64-bit hash (XXH3) of a world's state: every field of core::KUDAKU_STATE_FIELDS
// (core/state.hpp), in list order, so everything that influences the next step. The server
// publishes it every tick and the offline runner prints it, so equal hashes mean bit-identical
// simulations.
#pragma once

#include <cstdint>
#include <string>

#include "core/world.hpp"

namespace kudaku {

std::uint64_t state_hash(const core::State& state);

/// 16 lowercase hex digits.
std::string hash_hex(std::uint64_t h);

}  // namespace kudaku
