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
  }
  return "unknown";
}

Outcome classify_outcome(const ClassifierDesc& c, double yielded_fraction, double broken_fraction,
                         double largest_fragment_share) {
  if (largest_fragment_share < c.smash_max_largest_share) return Outcome::kSmash;
  if (largest_fragment_share < c.disunion_max_largest_share) return Outcome::kDisunion;
  if (yielded_fraction >= c.crush_min_yielded && broken_fraction <= c.crush_max_broken) {
    return Outcome::kCrush;
  }
  if (broken_fraction > 0.0 || yielded_fraction > c.stability_max_yielded) return Outcome::kCrack;
  return Outcome::kStability;
}

}  // namespace kudaku::core
