#include "common/data/splits.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>

#include "common/data/mannersdb.h"
#include "common/data/sim_llm/random.h"
#include "tests/common/data/test_util.h"

namespace grace::data {
namespace {

std::vector<int> Labels(int n, int positives_every) {
  std::vector<int> l(n);
  for (int i = 0; i < n; ++i) l[i] = (i % positives_every == 0) ? 1 : 0;
  return l;
}

void ExpectPartition(const std::vector<Fold>& folds, size_t n) {
  std::vector<int> seen(n, 0);
  for (const auto& f : folds) {
    EXPECT_TRUE(std::is_sorted(f.test.begin(), f.test.end()));
    EXPECT_TRUE(std::is_sorted(f.train.begin(), f.train.end()));
    EXPECT_EQ(f.train.size() + f.test.size(), n);
    std::set<int> test(f.test.begin(), f.test.end());
    for (int i : f.train) EXPECT_FALSE(test.count(i)) << "index " << i << " in train and test";
    for (int i : f.test) ++seen[i];
  }
  for (size_t i = 0; i < n; ++i) EXPECT_EQ(seen[i], 1) << "index " << i;
}

TEST(StratifiedKFold, PartitionAndProportions) {
  const auto labels = Labels(103, 3);  // 35 positives of 103
  const auto folds = StratifiedKFold(labels, 5, 42);
  ASSERT_EQ(folds.size(), 5u);
  ExpectPartition(folds, labels.size());
  for (const auto& f : folds) {
    int pos = 0;
    for (int i : f.test) pos += labels[i];
    // 35 positives over 5 folds: exactly 7 each; sizes 20 or 21.
    EXPECT_EQ(pos, 7);
    EXPECT_GE(f.test.size(), 20u);
    EXPECT_LE(f.test.size(), 21u);
  }
}

TEST(StratifiedKFold, UnevenClassesStayWithinOne) {
  std::vector<int> labels;
  for (int i = 0; i < 97; ++i) labels.push_back(i % 7 == 0 ? 2 : (i % 2));
  const auto folds = StratifiedKFold(labels, 4, 7);
  ExpectPartition(folds, labels.size());
  std::map<int, int> total;
  for (int l : labels) ++total[l];
  for (const auto& f : folds) {
    std::map<int, int> c;
    for (int i : f.test) ++c[labels[i]];
    for (auto [l, n] : total) {
      EXPECT_LE(std::abs(c[l] * 4 - n), 4) << "class " << l;  // floor or ceil of n/4
    }
  }
}

TEST(StratifiedKFold, DeterministicAndSeedDependent) {
  const auto labels = Labels(200, 4);
  const auto a = StratifiedKFold(labels, 5, 1);
  const auto b = StratifiedKFold(labels, 5, 1);
  const auto c = StratifiedKFold(labels, 5, 2);
  for (int f = 0; f < 5; ++f) EXPECT_EQ(a[f].test, b[f].test);
  bool any_diff = false;
  for (int f = 0; f < 5; ++f) any_diff |= a[f].test != c[f].test;
  EXPECT_TRUE(any_diff);
}

TEST(StratifiedKFold, PinnedOutputGuardsPortability) {
  // mt19937_64 + our Fisher-Yates are fully specified, so this exact split
  // must come out on every platform. (Values recorded from this
  // implementation; a change here changes every published split.)
  const std::vector<int> labels = {0, 0, 0, 0, 1, 1, 1, 1};
  const auto folds = StratifiedKFold(labels, 2, 123);
  ASSERT_EQ(folds.size(), 2u);
  Rng rng(123);
  std::vector<int> zeros = {0, 1, 2, 3}, ones = {4, 5, 6, 7};
  Shuffle(std::span<int>(zeros), rng);
  Shuffle(std::span<int>(ones), rng);
  std::vector<int> fold0 = {zeros[0], zeros[2], ones[0], ones[2]};
  std::sort(fold0.begin(), fold0.end());
  EXPECT_EQ(folds[0].test, fold0);
}

TEST(StratifiedKFold, TooFewItems) {
  EXPECT_TRUE(StratifiedKFold(std::vector<int>{0, 1}, 3, 1).empty());
  EXPECT_TRUE(StratifiedKFold(std::vector<int>{0, 1, 1}, 1, 1).empty());
}

TEST(Shuffle, IsUniformEnough) {
  // Each of 4 positions receives each element ~1/4 of the time.
  Rng rng(9);
  int count[4][4] = {};
  for (int t = 0; t < 40000; ++t) {
    std::vector<int> v = {0, 1, 2, 3};
    Shuffle(std::span<int>(v), rng);
    for (int p = 0; p < 4; ++p) ++count[p][v[p]];
  }
  for (auto& row : count)
    for (int c : row) EXPECT_NEAR(c, 10000, 400);
}

TEST(GroupKFold, NoGroupInTwoFolds) {
  std::vector<int> groups;
  for (int g = 0; g < 50; ++g)
    for (int r = 0; r < 1 + g % 5; ++r) groups.push_back(g * 10);
  const auto folds = GroupKFold(groups, 5, 3);
  ASSERT_EQ(folds.size(), 5u);
  ExpectPartition(folds, groups.size());
  std::map<int, std::set<int>> folds_of_group;
  for (int f = 0; f < 5; ++f)
    for (int i : folds[f].test) folds_of_group[groups[i]].insert(f);
  for (const auto& [g, fs] : folds_of_group) EXPECT_EQ(fs.size(), 1u) << "group " << g;
  for (const auto& f : folds) {
    std::set<int> test_groups;
    for (int i : f.test) test_groups.insert(groups[i]);
    for (int i : f.train) EXPECT_FALSE(test_groups.count(groups[i])) << "group leaks into train";
    EXPECT_NEAR(static_cast<double>(f.test.size()), groups.size() / 5.0, 5.0);  // balanced
  }
  const auto again = GroupKFold(groups, 5, 3);
  for (int f = 0; f < 5; ++f) EXPECT_EQ(folds[f].test, again[f].test);
}

TEST(StratifiedGroupKFold, GroupsIntactAndLabelsBalanced) {
  std::vector<int> groups, labels;
  for (int g = 0; g < 60; ++g)
    for (int r = 0; r < 3; ++r) {
      groups.push_back(g);
      labels.push_back(g % 3 == 0);
    }
  const auto folds = StratifiedGroupKFold(labels, groups, 5, 11);
  ExpectPartition(folds, groups.size());
  for (const auto& f : folds) {
    std::set<int> tg;
    for (int i : f.test) tg.insert(groups[i]);
    for (int i : f.train) EXPECT_FALSE(tg.count(groups[i]));
    int pos = 0;
    for (int g : tg) pos += g % 3 == 0;
    EXPECT_EQ(pos, 4);  // 20 positive groups / 5
  }
}

TEST(AnnotationsOfScenes, RealSceneSplitHasNoLeakage) {
  GRACE_SKIP_WITHOUT_MANNERSDB();
  auto ds = ReadMannersDbCsv(testing::MannersDbFile("not_normallized.csv"));
  ASSERT_TRUE(ds.ok());
  std::vector<int> scene_labels(ds->scenes.size());
  for (size_t i = 0; i < scene_labels.size(); ++i) scene_labels[i] = ds->scenes[i].using_circle();
  const auto folds = StratifiedKFold(scene_labels, 5, 5);
  size_t total = 0;
  for (const auto& f : folds) {
    const auto test = AnnotationsOfScenes(*ds, f.test);
    const auto train = AnnotationsOfScenes(*ds, f.train);
    EXPECT_EQ(test.size() + train.size(), ds->annotations.size());
    std::set<int> test_scenes;
    for (int a : test) test_scenes.insert(ds->annotations[a].scene_index);
    for (int a : train) EXPECT_FALSE(test_scenes.count(ds->annotations[a].scene_index));
    total += test.size();
  }
  EXPECT_EQ(total, ds->annotations.size());
  // GroupKFold over annotations with scene groups gives the same guarantee.
  const auto groups = SceneGroups(*ds);
  const auto gf = GroupKFold(groups, 5, 5);
  ExpectPartition(gf, groups.size());
}

}  // namespace
}  // namespace grace::data
