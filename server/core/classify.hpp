// Outcome classes of a body after an impact (MODEL.md, "Drop test"), from measured state.
#pragma once

#include <string_view>

namespace kudaku::core {

struct ClassifierDesc;

enum class Outcome { kStability, kCrack, kCrush, kDisunion, kSmash };

std::string_view outcome_name(Outcome o);

/// Decide the class from the fractions of yielded and broken springs and the share of the largest
/// fragment, with the thresholds of `c` (docs/model.md, "Outcome classes").
Outcome classify_outcome(const ClassifierDesc& c, double yielded_fraction, double broken_fraction,
                         double largest_fragment_share);

}  // namespace kudaku::core
