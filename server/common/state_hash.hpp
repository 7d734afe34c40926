// A 64-bit hash of a world's state: the tick, positions, velocities and every spring's state.
// The server publishes it every tick and the offline runner prints it, so equal hashes mean
// bit-identical simulations.
#pragma once

#include <cstdint>
#include <string>

#include "core/world.hpp"

namespace kudaku {

std::uint64_t state_hash(const core::State& state);

/// 16 lowercase hex digits.
std::string hash_hex(std::uint64_t h);

}  // namespace kudaku
