#include "core/classify.hpp"

#include "core/scene.hpp"

namespace kudaku::core {

std::string_view outcome_name(Outcome o) {
  switch (o) {
    case Outcome::kStability: return "stability";
    case Outcome::kCrack: return "crack";
    case Outcome::kCrush: return "crush";
    case Outcome::kDisunion: return "disunion";
    case Outcome::kSmash: return "smash";
    case Outcome::kDent: return "dent";
  }
  return "unknown";
}

Outcome classify_outcome(const ClassifierDesc& c, const OutcomeMeasures& m) {
  if (m.largest_fragment_share < c.smash_max_largest_share) return Outcome::kSmash;
  if (m.largest_fragment_share < c.disunion_max_largest_share) return Outcome::kDisunion;
  if (m.shape_change >= c.crush_min_shape_change) return Outcome::kCrush;
  if (m.broken_fraction > 0.0) return Outcome::kCrack;
  if (m.yielded_fraction > c.stability_max_yielded) return Outcome::kDent;
  return Outcome::kStability;
}

}  // namespace kudaku::core
