#include "common/memory/recall.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace grace::memory {

double FeatureDistance(std::span<const double> a, std::span<const double> b) {
  if (a.size() != b.size() || a.empty()) return std::numeric_limits<double>::infinity();
  double sum = 0.0;
  for (size_t i = 0; i < a.size(); ++i) sum += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(sum / static_cast<double>(a.size()));
}

std::optional<Recollection> Recall(std::span<const MemoryRecord> memories, std::span<const double> features,
                                   int64_t now_ms, const RecallOptions& options) {
  struct Near {
    double distance;
    const MemoryRecord* record;
  };
  std::vector<Near> near;
  for (const MemoryRecord& m : memories) {
    const double d = FeatureDistance(m.features, features);
    if (d <= options.max_distance) near.push_back({d, &m});
  }
  if (near.empty()) return std::nullopt;
  // Ties (the same scene remembered twice) go to the newer memory.
  std::sort(near.begin(), near.end(), [](const Near& a, const Near& b) {
    if (a.distance != b.distance) return a.distance < b.distance;
    return a.record->created_unix_ms > b.record->created_unix_ms;
  });
  if (static_cast<int>(near.size()) > std::max(1, options.k)) near.resize(static_cast<size_t>(std::max(1, options.k)));
  Recollection out;
  out.nearest_distance = near.front().distance;
  core::Labels sum{};
  double total = 0.0;
  for (const Near& n : near) {
    const double closeness = options.max_distance > 0 ? 1.0 - n.distance / options.max_distance : 1.0;
    const double age = static_cast<double>(std::max<int64_t>(0, now_ms - n.record->created_unix_ms));
    const double recency = options.half_life_ms > 0 ? std::pow(0.5, age / static_cast<double>(options.half_life_ms)) : 1.0;
    // A memory at exactly the cut-off still counts a little.
    const double w = std::max(closeness, 1e-3) * recency;
    for (int c = 0; c < core::kCategoryCount; ++c) sum[c] += w * n.record->labels[c];
    total += w;
    out.ids.push_back(n.record->id);
  }
  for (int c = 0; c < core::kCategoryCount; ++c) out.labels[c] = total > 0 ? sum[c] / total : core::kNeutralLabel;
  return out;
}

}  // namespace grace::memory
