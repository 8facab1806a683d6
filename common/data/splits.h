// Cross-validation splits: stratified k-fold over labels and k-fold over
// groups (all annotations of a scene stay on one side). Deterministic on
// every platform: std::mt19937_64 seeded with `seed` and our own
// Fisher-Yates (common/data/sim_llm/random.h), never std::shuffle.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "common/data/dataset.h"

namespace grace::data {

struct Fold {
  std::vector<int> train;  // ascending indices
  std::vector<int> test;   // ascending indices
};

// k folds over indices 0..labels.size()-1. For each class (ascending label
// value) its indices are shuffled with the seed and dealt round-robin to the
// folds, continuing the deal where the previous class stopped, so each
// fold's class proportions match the whole and fold sizes differ by at most
// one. Every index is in exactly one test fold. Returns no folds when k < 2
// or there are fewer than k items.
std::vector<Fold> StratifiedKFold(std::span<const int> labels, int k, uint64_t seed);

// k folds over indices 0..groups.size()-1 such that no group value appears in
// two test folds. Groups are shuffled with the seed, then assigned largest
// first (stable, so equal sizes keep the shuffled order) to the fold with the
// fewest items so far. Returns no folds when k < 2 or there are fewer than k
// distinct groups.
std::vector<Fold> GroupKFold(std::span<const int> groups, int k, uint64_t seed);

// Stratified k-fold over groups: each group has one label (e.g. a scene's
// certainty label); groups are stratified by label, then expanded. Inputs are
// per item; labels must be constant within a group (the first item's label
// is used).
std::vector<Fold> StratifiedGroupKFold(std::span<const int> labels, std::span<const int> groups, int k,
                                       uint64_t seed);

// Annotation indices (ascending) whose scene_index is one of scene_indices.
std::vector<int> AnnotationsOfScenes(const Dataset& dataset, std::span<const int> scene_indices);

// Scene index of each annotation, for GroupKFold over a dataset's annotations.
std::vector<int> SceneGroups(const Dataset& dataset);
// The same for the listed annotations (indices into dataset.annotations).
std::vector<int> SceneGroups(const Dataset& dataset, std::span<const int> annotations);

}  // namespace grace::data
