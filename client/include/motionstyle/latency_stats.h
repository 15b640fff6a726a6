// Latency samples and their summary (count, mean, percentiles, max) for the load test and
// StylizeClip's per-frame timing.
#pragma once

#include <cstdint>
#include <vector>

namespace motionstyle {

struct LatencySummary {
  std::int64_t count = 0;
  double mean_ms = 0;
  double p50_ms = 0;
  double p90_ms = 0;
  double p99_ms = 0;
  double max_ms = 0;
};

// The q-quantile (q in [0, 1]) of `sorted_ms` (ascending) by the nearest-rank method: the
// smallest sample with at least ceil(q * n) samples at or below it (q = 0 gives the
// minimum). 0 for no samples.
double Percentile(const std::vector<double>& sorted_ms, double q);

// Summary of `samples_ms` in any order (sorted in place). All zero for no samples.
LatencySummary Summarize(std::vector<double>& samples_ms);

}  // namespace motionstyle
