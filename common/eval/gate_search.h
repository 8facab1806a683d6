// Randomized hyper-parameter search spaces of the gate families. Each family
// has documented distributions (SearchSpaceDescription, also written into
// artifacts and `grace eval gate --json`) and a default number of candidates,
// chosen so the whole Table I (10 rows x 5 outer x 5 inner folds) on real
// MANNERS-DB runs in a few minutes on 2 cores.
#pragma once

#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/ml/gate/gate_model.h"

namespace grace::eval {

// Candidates per family when the caller does not say:
// lr 30, svm 30, svm_bagging 30 (the svm candidates, bagged), rf 12, gb 12,
// knn 30, mlp 10.
int DefaultCandidateCount(ml::GateFamily family);

// `count` candidates drawn from the family's distributions with a
// std::mt19937_64 seeded by (seed, family); the same seed gives the same list.
std::vector<ml::HyperParams> SampleCandidates(ml::GateFamily family, int count, uint64_t seed);

// {"C": "loguniform(0.001, 100)", ...}: the distributions, for humans.
nlohmann::json SearchSpaceDescription(ml::GateFamily family);

}  // namespace grace::eval
