// Seeded random inputs for the property tests: valid scenes (every feature
// in its range or its "absent" sentinel, circle XOR arrow, with or without a
// robot), so that a test can draw many cases and report the seed and case
// number of the one that failed. Header only: each test binary that uses it
// includes it (tests/common/api, tests/common/core, tests/common/llm).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <string>

#include "common/core/schema.h"

namespace grace::core::proptest {

// The seed the property tests start from; GRACE_PROPERTY_SEED overrides it
// (a failure message names the seed and the case, so it can be replayed).
inline uint64_t PropertySeed() {
  const char* v = std::getenv("GRACE_PROPERTY_SEED");
  return v && *v ? std::strtoull(v, nullptr, 10) : 20261221u;
}

// A value in [lo, hi]; a third of the draws are "round" (two decimals), as
// real features are, and the rest are arbitrary doubles, so that a
// conversion that loses precision shows.
inline double Uniform(std::mt19937_64& rng, double lo, double hi) {
  const double v = std::uniform_real_distribution<double>(lo, hi)(rng);
  if (rng() % 3 == 0) return std::clamp(std::round(v * 100) / 100, lo, hi);
  return v;
}

inline Scene RandomScene(std::mt19937_64& rng, const std::string& id = "s") {
  Scene scene;
  scene.id = id;
  const auto robots = Robots();
  // A quarter MANNERS-DB (no robot), the rest one of the three robots.
  scene.robot = rng() % 4 == 0 ? Robot::kUnspecified : robots[rng() % robots.size()];
  const auto specs = SceneFeatures();
  for (int i = 0; i < kSceneFeatureCount; ++i) {
    const FeatureSpec& spec = specs[i];
    double& v = scene.features[i];
    switch (spec.kind) {
      case FeatureKind::kFlag:
        v = static_cast<double>(rng() % 2);
        break;
      case FeatureKind::kCount:
        v = static_cast<double>(rng() % (static_cast<uint64_t>(spec.max) + 1));
        break;
      case FeatureKind::kDirection:
        v = rng() % 5 == 0 ? kAbsentDirection : Uniform(rng, spec.min, spec.max);
        break;
      case FeatureKind::kDistance:
      case FeatureKind::kRadius:
        v = rng() % 5 == 0 ? kAbsentDistance : Uniform(rng, spec.min, spec.max);
        break;
    }
  }
  const bool circle = rng() % 2 == 0;
  scene.features[kUsingCircleIndex] = circle ? 1 : 0;
  scene.features[kUsingArrowIndex] = circle ? 0 : 1;
  return scene;
}

}  // namespace grace::core::proptest
