// Percentiles of a series of samples, for timing summaries.
#pragma once

#include <cstddef>
#include <vector>

namespace kudaku {

struct Percentiles {
  double p50 = 0, p90 = 0, p99 = 0, p999 = 0, max = 0, mean = 0;
  std::size_t count = 0;
};

/// Nearest-rank percentiles; sorts a copy of the samples (not for the real-time loop).
Percentiles percentiles(std::vector<double> samples);

}  // namespace kudaku
