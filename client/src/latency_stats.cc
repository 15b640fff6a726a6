#include "motionstyle/latency_stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace motionstyle {

double Percentile(const std::vector<double>& sorted_ms, double q) {
  if (sorted_ms.empty()) return 0;
  const double n = static_cast<double>(sorted_ms.size());
  // Nearest rank: rank ceil(q n), 1-based, at least 1. The epsilon keeps 0.9 * 10 at 9.
  const auto rank = static_cast<std::size_t>(std::max(1.0, std::ceil(q * n - 1e-9)));
  return sorted_ms[std::min(rank, sorted_ms.size()) - 1];
}

LatencySummary Summarize(std::vector<double>& samples_ms) {
  LatencySummary s;
  if (samples_ms.empty()) return s;
  std::sort(samples_ms.begin(), samples_ms.end());
  s.count = static_cast<std::int64_t>(samples_ms.size());
  s.mean_ms = std::accumulate(samples_ms.begin(), samples_ms.end(), 0.0) / samples_ms.size();
  s.p50_ms = Percentile(samples_ms, 0.50);
  s.p90_ms = Percentile(samples_ms, 0.90);
  s.p99_ms = Percentile(samples_ms, 0.99);
  s.max_ms = samples_ms.back();
  return s;
}

}  // namespace motionstyle
