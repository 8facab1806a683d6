// Correcting from memory: the k remembered scenes of one user nearest to a
// new scene (RMS distance on the gate's scaled features), within a cut-off,
// their labels averaged with weights that fall with distance and age.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "common/memory/memory_store.h"

namespace grace::memory {

struct RecallOptions {
  int k = 3;
  // RMS distance per scaled feature (standard deviations) beyond which a
  // memory is not similar enough to use.
  double max_distance = 1.0;
  // A memory's weight halves every half_life_ms (0 = no decay).
  int64_t half_life_ms = 30LL * 24 * 3600 * 1000;
};

struct Recollection {
  core::Labels labels{};         // weighted mean of the memories' labels
  std::vector<std::string> ids;  // the memories used, nearest first
  double nearest_distance = 0.0;
};

// RMS of the per-feature difference; infinity when the lengths differ.
double FeatureDistance(std::span<const double> a, std::span<const double> b);

// Weight of a memory: (1 - d / max_distance) x 0.5^(age / half_life).
// nullopt when no memory is within max_distance.
std::optional<Recollection> Recall(std::span<const MemoryRecord> memories, std::span<const double> features,
                                   int64_t now_ms, const RecallOptions& options);

}  // namespace grace::memory
