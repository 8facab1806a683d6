#include "common/data/splits.h"

#include <algorithm>
#include <map>

#include "common/data/sim_llm/random.h"

namespace grace::data {
namespace {

std::vector<Fold> FoldsFromAssignment(const std::vector<int>& fold_of, int k) {
  std::vector<Fold> folds(k);
  for (size_t i = 0; i < fold_of.size(); ++i) {
    for (int f = 0; f < k; ++f) {
      (f == fold_of[i] ? folds[f].test : folds[f].train).push_back(static_cast<int>(i));
    }
  }
  return folds;
}

}  // namespace

std::vector<Fold> StratifiedKFold(std::span<const int> labels, int k, uint64_t seed) {
  if (k < 2 || labels.size() < static_cast<size_t>(k)) return {};
  std::map<int, std::vector<int>> by_class;  // ordered: deterministic class order
  for (size_t i = 0; i < labels.size(); ++i) by_class[labels[i]].push_back(static_cast<int>(i));
  Rng rng(seed);
  std::vector<int> fold_of(labels.size(), 0);
  int next = 0;
  for (auto& [label, idx] : by_class) {
    Shuffle(std::span<int>(idx), rng);
    for (int i : idx) {
      fold_of[i] = next;
      next = (next + 1) % k;
    }
  }
  return FoldsFromAssignment(fold_of, k);
}

std::vector<Fold> GroupKFold(std::span<const int> groups, int k, uint64_t seed) {
  if (k < 2) return {};
  std::map<int, int> size_of;
  for (int g : groups) ++size_of[g];
  if (size_of.size() < static_cast<size_t>(k)) return {};
  std::vector<std::pair<int, int>> order(size_of.begin(), size_of.end());  // (group, size)
  Rng rng(seed);
  Shuffle(std::span<std::pair<int, int>>(order), rng);
  std::stable_sort(order.begin(), order.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  std::vector<int> load(k, 0);
  std::map<int, int> fold_of_group;
  for (const auto& [g, n] : order) {
    const int f = static_cast<int>(std::min_element(load.begin(), load.end()) - load.begin());
    fold_of_group[g] = f;
    load[f] += n;
  }
  std::vector<int> fold_of(groups.size());
  for (size_t i = 0; i < groups.size(); ++i) fold_of[i] = fold_of_group[groups[i]];
  return FoldsFromAssignment(fold_of, k);
}

std::vector<Fold> StratifiedGroupKFold(std::span<const int> labels, std::span<const int> groups, int k,
                                       uint64_t seed) {
  std::vector<int> group_ids, group_labels;
  std::map<int, int> index_of_group;
  for (size_t i = 0; i < groups.size() && i < labels.size(); ++i) {
    if (index_of_group.emplace(groups[i], static_cast<int>(group_ids.size())).second) {
      group_ids.push_back(groups[i]);
      group_labels.push_back(labels[i]);
    }
  }
  std::vector<Fold> group_folds = StratifiedKFold(group_labels, k, seed);
  if (group_folds.empty()) return {};
  std::vector<int> fold_of_group(group_ids.size());
  for (int f = 0; f < k; ++f) {
    for (int gi : group_folds[f].test) fold_of_group[gi] = f;
  }
  std::vector<int> fold_of(groups.size());
  for (size_t i = 0; i < groups.size(); ++i) fold_of[i] = fold_of_group[index_of_group[groups[i]]];
  return FoldsFromAssignment(fold_of, k);
}

std::vector<int> AnnotationsOfScenes(const Dataset& dataset, std::span<const int> scene_indices) {
  std::vector<char> wanted(dataset.scenes.size(), 0);
  for (int s : scene_indices) {
    if (s >= 0 && static_cast<size_t>(s) < wanted.size()) wanted[s] = 1;
  }
  std::vector<int> out;
  for (size_t i = 0; i < dataset.annotations.size(); ++i) {
    const int s = dataset.annotations[i].scene_index;
    if (s >= 0 && static_cast<size_t>(s) < wanted.size() && wanted[s]) out.push_back(static_cast<int>(i));
  }
  return out;
}

std::vector<int> SceneGroups(const Dataset& dataset) {
  std::vector<int> g;
  g.reserve(dataset.annotations.size());
  for (const auto& a : dataset.annotations) g.push_back(a.scene_index);
  return g;
}

std::vector<int> SceneGroups(const Dataset& dataset, std::span<const int> annotations) {
  std::vector<int> g;
  g.reserve(annotations.size());
  for (int a : annotations) g.push_back(dataset.annotations[a].scene_index);
  return g;
}

}  // namespace grace::data
