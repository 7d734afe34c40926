// The search kernels of the contact list build (internal to core; core/contact_broad.cpp): for
// one candidate, the entries of its runs of the sorted candidates (the rest of its cell and the
// cell above it, and the four runs of three cells of one half of its neighbours) within the pair
// radius.
//
// Two paths that give the same list (tests/core/test_kernels.cpp): the portable one collects the
// hits (SSE2, two entries at a time, then a scalar tail) and the caller drops the ones joined to
// the candidate by a connected spring (marks per mass); the AVX2 one tests four entries at a time
// in a copy of the sorted x in which the caller has hidden the candidate's joined neighbours
// (moved far away), so every entry within reach is a pair and is written at once. The distances
// are computed with the same operations in the same order on both (never FMA). Why the AVX2 path
// hides instead of marking: a mark read for each hit (most hits are the candidate's own lattice
// neighbours) decides where the next pair is stored, and a store whose address waits for a load
// holds back the loads after it; that compaction cost more than the tests themselves, where the
// hidden neighbours are never hits and the rare pairs are written under a branch that is rarely
// taken.
#pragma once

#include <cstddef>

#include "core/scratch.hpp"
#include "core/types.hpp"

namespace kudaku::core {

/// A candidate's five runs [begin, end) of sorted positions, ascending and disjoint.
struct ContactRuns {
  Index begin[5], end[5];
};

/// {min(a, b), max(a, b)} without a branch (a compiler may branch on std::min, and which of a
/// candidate and its hit has the lower index is a coin toss).
inline IndexPair ordered_pair(Index a, Index b) {
  const Index d = (b - a) & (Index{0} - static_cast<Index>(b < a));  // b - a if b < a, else 0
  return {a + d, b - d};
}

/// The sorted positions k of the runs with (X[k] - px)^2 + (Y[k] - py)^2 + (Z[k] - pz)^2 <= r2,
/// in order, into hits; returns their count. No branch depends on the entries: each is written
/// and counted only if within reach. hits needs room for one entry past the last hit.
Index contact_hits_sse2(const double* X, const double* Y, const double* Z, const ContactRuns& runs,
                        double px, double py, double pz, double r2, Index* hits);

/// Candidate i's pairs {min(i, j), max(i, j)}, j = smass[k], with the entries k of the runs within
/// squared distance r2, appended in order to out[np, cap); returns the new count, or cap + 1 when
/// they do not fit (then what was written below cap is the same as the portable path's, and the
/// caller counts what is dropped). X is the sorted x with the candidate's joined neighbours
/// hidden (std::numeric_limits<double>::max()); X, Y, Z and smass need room for 3 entries past
/// the last run's end (read, masked by index). Only call it when cpu_has_avx2().
std::size_t contact_pairs_avx2(const double* X, const double* Y, const double* Z, const Index* smass,
                               const ContactRuns& runs, Index i, double px, double py, double pz,
                               double r2, IndexPair* out, std::size_t np, std::size_t cap);

}  // namespace kudaku::core
