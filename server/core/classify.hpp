// Outcome classes of a body after an impact (docs/model.md, "Outcome classes"): the paper's five
// (its 3.1), each decided by a measured criterion read from the paper's description, and "dent",
// the state the paper's five leave unnamed (springs yielded, none broken, the shape kept).
#pragma once

#include <string_view>

namespace kudaku::core {

struct ClassifierDesc;

/// The values 0-4 are the IDL's OUTCOME_* constants (idl/kudaku.idl); kDent is 5.
enum class Outcome { kStability = 0, kCrack = 1, kCrush = 2, kDisunion = 3, kSmash = 4, kDent = 5 };

std::string_view outcome_name(Outcome o);

/// What the classifier measures of a body (World::body_stats).
struct OutcomeMeasures {
  double yielded_fraction = 0;        ///< springs that yielded at least once
  double broken_fraction = 0;
  double largest_fragment_share = 1;  ///< masses in the largest connected piece
  double shape_change = 0;            ///< RMS shape change of that piece / the body's size
};

/// The class, in this order (thresholds from `c`):
///   smash      the largest piece holds less than smash_max_largest_share of the masses
///   disunion   less than disunion_max_largest_share
///   crush      in one piece, its shape changed by at least crush_min_shape_change
///   crack      in one piece, shape kept, some spring broken
///   dent       in one piece, shape kept, none broken, more than stability_max_yielded yielded
///   stability  no more than stability_max_yielded of the springs left the elastic range
Outcome classify_outcome(const ClassifierDesc& c, const OutcomeMeasures& m);

}  // namespace kudaku::core
