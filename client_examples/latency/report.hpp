// kudaku-latency's outputs: the JSON summary, the text summary and the two PNG charts.
#pragma once

#include "latency/latency_client.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <string>

namespace kudaku::latency {

/// The summary as JSON (docs/latency.md lists every field).
nlohmann::json result_json(const LatencyResult& r);

/// The summary as text, percentiles in us.
void print_result(std::FILE* out, const LatencyResult& r);

/// PREFIX_histogram.png (pose-to-force latency) and PREFIX_timeline.png (latency per command and
/// the server's wake-up lateness and step compute per tick over the run). Throws
/// std::runtime_error when a file cannot be written.
void write_charts(const LatencyResult& r, const std::string& prefix);

}  // namespace kudaku::latency
