#include "common/data/twin.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <set>
#include <vector>

#include "common/data/calibration.h"
#include "common/data/mannersdb.h"
#include "common/data/own_format.h"
#include "common/data/stats.h"
#include "tests/common/data/test_util.h"

namespace grace::data {
namespace {

data::TwinOptions Small(uint64_t seed, SceneSource source) {
  TwinOptions o;
  o.seed = seed;
  o.scenes_per_robot = 200;
  o.scene_source = source;
  return o;
}

TEST(Twin, GeneratedTwinIsByteIdenticalForOneSeedAndDiffersForAnother) {
  auto a = GenerateTwin(Small(7, SceneSource::kGenerate));
  auto b = GenerateTwin(Small(7, SceneSource::kGenerate));
  auto c = GenerateTwin(Small(8, SceneSource::kGenerate));
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(DatasetToCsv(*a), DatasetToCsv(*b));
  EXPECT_EQ(DatasetToJsonl(*a), DatasetToJsonl(*b));
  EXPECT_NE(DatasetToCsv(*a), DatasetToCsv(*c));
}

TEST(Twin, ResampledTwinIsByteIdenticalForOneSeedAndDiffersForAnother) {
  GRACE_SKIP_WITHOUT_MANNERSDB();
  auto real = ReadMannersDbCsv(testing::MannersDbFile("not_normallized.csv"));
  ASSERT_TRUE(real.ok());
  auto a = GenerateTwin(*real, Small(3, SceneSource::kResampleReal));
  auto b = GenerateTwin(*real, Small(3, SceneSource::kResampleReal));
  auto c = GenerateTwin(*real, Small(4, SceneSource::kResampleReal));
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(DatasetToCsv(*a), DatasetToCsv(*b));
  EXPECT_NE(DatasetToCsv(*a), DatasetToCsv(*c));
}

TEST(Twin, ShapeAndSyntheticFlag) {
  auto t = GenerateTwin(Small(1, SceneSource::kGenerate));
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_TRUE(t->synthetic);
  EXPECT_EQ(t->kind, core::DatasetKind::kMannersDbPlus);
  EXPECT_EQ(t->scenes.size(), 600u);
  const auto s = Summarize(*t);
  EXPECT_NEAR(s.annotators_per_scene_mean, 3.08, 0.1);
  EXPECT_GE(s.annotators_per_scene_min, 2);
  EXPECT_LE(s.annotators_per_scene_max, 4);
  EXPECT_EQ(s.robots_present, 3);
  std::set<std::string> ids;
  for (const auto& scene : t->scenes) {
    EXPECT_TRUE(core::ValidateScene(scene).ok()) << core::ValidateScene(scene).message();
    EXPECT_TRUE(ids.insert(scene.id).second) << "duplicate id " << scene.id;
  }
  for (const auto& a : t->annotations) {
    ASSERT_EQ(a.scores.size(), 9u);
    for (double v : a.scores) {
      EXPECT_GE(v, 1);
      EXPECT_LE(v, 5);
      EXPECT_EQ(v, std::round(v));
    }
    ASSERT_TRUE(a.explanation.has_value());
    EXPECT_FALSE(a.explanation_text.empty());
    EXPECT_FALSE(a.annotator_id.empty());
  }
  const std::string csv = DatasetToCsv(*t);
  EXPECT_NE(csv.find(",true\n"), std::string::npos);
  EXPECT_EQ(csv.find(",false\n"), std::string::npos);
}

TEST(Twin, ResampleNeedsRawRealData) {
  Dataset empty;
  EXPECT_FALSE(GenerateTwin(empty, Small(1, SceneSource::kResampleReal)).ok());
  EXPECT_FALSE(GenerateTwin(Small(1, SceneSource::kResampleReal)).ok());
}

TEST(Twin, GeneratorFollowsMannersDbRecipe) {
  for (uint64_t seed = 0; seed < 500; ++seed) {
    const core::Scene s = GenerateScene(seed, "g", core::Robot::kPepper);
    ASSERT_TRUE(core::ValidateScene(s).ok()) << core::ValidateScene(s).message();
    const auto& x = s.features;
    EXPECT_LE(x[2], 6);   // standing people
    EXPECT_LE(x[22], 2);  // children
    EXPECT_LE(x[24], 1);  // animals
    if (x[0] == 1) {
      EXPECT_GE(x[8], 0.5);
      EXPECT_LE(x[8], 3.0);
    } else {
      EXPECT_EQ(x[8], 0.0);
    }
    if (x[3] > 0) {
      EXPECT_GE(x[3], 3);  // a group has three or more
    }
    if (x[2] + x[22] == 0) {
      EXPECT_EQ(x[9], core::kAbsentDistance);
      EXPECT_EQ(x[12], core::kAbsentDirection);
    }
  }
}

TEST(Twin, ExplanationsAgreeWithScoreDepartures) {
  // An annotator whose explanation says "close" (robot_proximity = 0) scores
  // the floor cleaning lower than the scene's consensus on average.
  auto t = GenerateTwin(Small(5, SceneSource::kGenerate));
  ASSERT_TRUE(t.ok());
  double with = 0, without = 0;
  int n_with = 0, n_without = 0;
  const int vacuum = 0;
  for (const auto& a : t->annotations) {
    const auto& scene = t->scenes[a.scene_index];
    if (SceneReadings(scene)[5] > -0.35) continue;  // only scenes where someone is close
    const double dev = a.scores[vacuum] - ConsensusScore(scene, core::Action::kVacuumCleaning);
    if ((*a.explanation)[5] == 0.0) {
      with += dev;
      ++n_with;
    } else {
      without += dev;
      ++n_without;
    }
  }
  ASSERT_GT(n_with, 30);
  ASSERT_GT(n_without, 30);
  EXPECT_LT(with / n_with, without / n_without - 0.2);
}

TEST(Twin, LabelNoiseIsAboutFivePercent) {
  // Compare stored labels with the labels implied by the text: generate with
  // and without noise from the same seed; scores and text are identical
  // streams only without the noise draws, so compare noise=0 against the
  // readings-based truth instead: with noise 0 every non-neutral label has
  // the scene's pole.
  TwinOptions o = Small(9, SceneSource::kGenerate);
  o.label_noise = 0.0;
  auto clean = GenerateTwin(o);
  ASSERT_TRUE(clean.ok());
  int mismatched_pole = 0;
  for (const auto& a : clean->annotations) {
    const auto c = SceneReadings(clean->scenes[a.scene_index]);
    for (int k = 0; k < core::kCategoryCount; ++k) {
      const int v = core::DecodeLabel((*a.explanation)[k]);
      if (v != 0 && (v > 0) != (c[k] > 0)) ++mismatched_pole;
    }
  }
  EXPECT_EQ(mismatched_pole, 0);
  o.label_noise = 0.05;
  auto noisy = GenerateTwin(o);
  ASSERT_TRUE(noisy.ok());
  int wrong = 0, total = 0;
  for (const auto& a : noisy->annotations) {
    const auto c = SceneReadings(noisy->scenes[a.scene_index]);
    for (int k = 0; k < core::kCategoryCount; ++k) {
      const int v = core::DecodeLabel((*a.explanation)[k]);
      ++total;
      if (v != 0 && (v > 0) != (c[k] > 0)) ++wrong;  // flips to the wrong pole are visible
    }
  }
  // Roughly a third of the 5% noise lands on the opposite pole of a
  // salient reading, or on a pole at all for a neutral one; expect a small
  // but non-zero rate.
  EXPECT_GT(wrong, 0);
  EXPECT_LT(static_cast<double>(wrong) / total, 0.05);
}

TEST(Twin, ExplanationText) {
  core::Scene s = GenerateScene(2, "x", core::Robot::kNao);
  s.features[22] = 1;
  s.features[23] = s.features[9] == core::kAbsentDistance ? 0.6 : s.features[9];
  core::Labels l = core::NeutralLabels();
  l[5] = 0.0;  // too close
  const std::string text = ExplanationText(l, s, 1);
  EXPECT_TRUE(text.find("close") != std::string::npos || text.find("near") != std::string::npos) << text;
  EXPECT_NE(text.find("child"), std::string::npos) << text;
  EXPECT_EQ(text, ExplanationText(l, s, 1));
  EXPECT_FALSE(ExplanationText(core::NeutralLabels(), s, 1).empty());
  l[4] = 0.0;
  EXPECT_NE(ExplanationText(l, s, 3).find("NAO"), std::string::npos);
}

TEST(Twin, MannersDbViewMapsSlotEight) {
  auto t = GenerateTwin(Small(1, SceneSource::kGenerate));
  ASSERT_TRUE(t.ok());
  const Dataset v = MannersDbView(*t);
  ASSERT_EQ(v.slot_count(), 8);
  for (size_t i = 0; i < v.annotations.size(); ++i) {
    const bool circle = t->scenes[t->annotations[i].scene_index].using_circle();
    EXPECT_EQ(v.annotations[i].scores[7], t->annotations[i].scores[circle ? 7 : 8]);
  }
}

// Area under the ROC curve of `score` for `label` (1 = positive), ties
// counted half.
double Auc(const std::vector<double>& score, const std::vector<int>& label) {
  std::vector<size_t> order(score.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return score[a] < score[b]; });
  double rank_sum = 0, positives = 0;
  for (size_t i = 0; i < order.size();) {
    size_t j = i;
    while (j < order.size() && score[order[j]] == score[order[i]]) ++j;
    const double mid_rank = (i + 1 + j) / 2.0;  // 1-based average rank of the tie block
    for (size_t k = i; k < j; ++k) {
      if (label[order[k]]) {
        rank_sum += mid_rank;
        ++positives;
      }
    }
    i = j;
  }
  const double negatives = static_cast<double>(score.size()) - positives;
  if (positives == 0 || negatives == 0) return 0.5;
  return (rank_sum - positives * (positives + 1) / 2) / (positives * negatives);
}

// A learner that knows nothing of the twin's model: ridge regression of the
// weak label on the gate's 32 inputs (29 raw features, standardised on the
// training half, + robot one-hot), trained on even scenes, scored by AUC on
// odd scenes. Cheap stand-in for the gate's nested CV.
double HeldOutLinearAuc(const Dataset& ds, const std::vector<int>& label) {
  const int p = core::kSceneFeatureCount + 3 + 1;  // + intercept
  auto row = [&](size_t i) {
    std::vector<double> x(ds.scenes[i].features.begin(), ds.scenes[i].features.end());
    for (core::Robot r : core::Robots()) x.push_back(ds.scenes[i].robot == r ? 1.0 : 0.0);
    return x;
  };
  std::vector<double> mean(p - 1, 0.0), sd(p - 1, 0.0);
  double n_train = 0;
  for (size_t i = 0; i < ds.scenes.size(); i += 2) {
    const auto x = row(i);
    for (int j = 0; j < p - 1; ++j) mean[j] += x[j];
    ++n_train;
  }
  for (double& m : mean) m /= n_train;
  for (size_t i = 0; i < ds.scenes.size(); i += 2) {
    const auto x = row(i);
    for (int j = 0; j < p - 1; ++j) sd[j] += (x[j] - mean[j]) * (x[j] - mean[j]);
  }
  for (double& v : sd) v = v > 0 ? std::sqrt(v / n_train) : 1.0;
  auto standard = [&](size_t i) {
    auto x = row(i);
    for (int j = 0; j < p - 1; ++j) x[j] = (x[j] - mean[j]) / sd[j];
    x.push_back(1.0);
    return x;
  };
  std::vector<std::vector<double>> a(p, std::vector<double>(p, 0.0));
  std::vector<double> b(p, 0.0);
  for (size_t i = 0; i < ds.scenes.size(); i += 2) {
    const auto x = standard(i);
    for (int j = 0; j < p; ++j) {
      for (int k = 0; k < p; ++k) a[j][k] += x[j] * x[k];
      b[j] += x[j] * label[i];
    }
  }
  for (int j = 0; j < p - 1; ++j) a[j][j] += 10.0;  // ridge, intercept unpenalised
  // Gaussian elimination (a is symmetric positive definite).
  for (int c = 0; c < p; ++c) {
    for (int r = c + 1; r < p; ++r) {
      const double f = a[r][c] / a[c][c];
      for (int k = c; k < p; ++k) a[r][k] -= f * a[c][k];
      b[r] -= f * b[c];
    }
  }
  std::vector<double> w(p);
  for (int i = p - 1; i >= 0; --i) {
    double v = b[i];
    for (int k = i + 1; k < p; ++k) v -= a[i][k] * w[k];
    w[i] = v / a[i][i];
  }
  std::vector<double> score;
  std::vector<int> held_out;
  for (size_t i = 1; i < ds.scenes.size(); i += 2) {
    const auto x = standard(i);
    double s = 0;
    for (int j = 0; j < p; ++j) s += w[j] * x[j];
    score.push_back(s);
    held_out.push_back(label[i]);
  }
  return Auc(score, held_out);
}

TEST(TwinHelpers, AucOfPerfectReversedAndTiedScores) {
  EXPECT_DOUBLE_EQ(Auc({0.1, 0.2, 0.8, 0.9}, {0, 0, 1, 1}), 1.0);
  EXPECT_DOUBLE_EQ(Auc({0.9, 0.8, 0.2, 0.1}, {0, 0, 1, 1}), 0.0);
  EXPECT_DOUBLE_EQ(Auc({0.5, 0.5, 0.5, 0.5}, {0, 1, 0, 1}), 0.5);
  EXPECT_DOUBLE_EQ(Auc({0.1, 0.4, 0.35, 0.8}, {0, 0, 1, 1}), 0.75);
}

TEST(Twin, DisagreementFollowsTheRealMannersDbDirections) {
  // Food in an empty room splits people, floor cleaning there does not
  // (real MANNERS-DB: variance 2.3 vs 1.4 and 1.1 vs 1.4).
  core::Scene room = GenerateScene(4, "r", core::Robot::kPepper);
  for (double& v : room.features) v = 0;
  room.features[0] = 1;
  room.features[8] = 1.75;
  for (int f : {4, 5, 9, 10, 11, 23, 25}) room.features[f] = core::kAbsentDistance;
  for (int f : {12, 13, 14, 15}) room.features[f] = core::kAbsentDirection;
  room.features[28] = 1;
  ASSERT_TRUE(core::ValidateScene(room).ok()) << core::ValidateScene(room).message();
  EXPECT_EQ(DisagreementFeatures(room)[0], 1.0);  // empty
  // Gain 2.5 (generator version 3): the empty-room food level is ~1.44.
  EXPECT_GT(DisagreementLevel(room, core::Action::kCarryWarmFood), 1.3);
  EXPECT_LT(DisagreementLevel(room, core::Action::kVacuumCleaning), 1.0);
  // Arrow scenes are disputed more than circle scenes, all else equal.
  core::Scene arrow = room;
  arrow.features[0] = 0;
  arrow.features[1] = 1;
  arrow.features[8] = 0;
  EXPECT_GT(SceneDisagreement(arrow), SceneDisagreement(room));
  // The level is a function of the features, not of the scene id.
  core::Scene renamed = arrow;
  renamed.id = "other";
  EXPECT_EQ(SceneDisagreement(renamed), SceneDisagreement(arrow));
}

// Version 1 of the twin had weak labels no learner could predict (gate
// balanced accuracy 0.50 for every family). These fail if that comes back.
TEST(Twin, WeakLabelsFollowSceneFeaturesOnGeneratedScenes) {
  TwinOptions o;
  o.seed = 1;
  o.scenes_per_robot = 1000;
  o.scene_source = SceneSource::kGenerate;
  auto t = GenerateTwin(o);
  ASSERT_TRUE(t.ok());
  const auto labels = UncertainClusterLabels(*t);
  const double r = WeakLabelDisagreementCorrelation(*t);
  const double auc = HeldOutLinearAuc(*t, labels);
  std::cout << "generated twin: weak label vs SceneDisagreement r = " << r << ", held-out linear AUC = " << auc << "\n";
  EXPECT_GT(r, 0.15);
  EXPECT_GT(auc, 0.58);
  // Real humans are not that predictable: the twin must not be either.
  EXPECT_LT(auc, 0.85);
}

TEST(Twin, WeakLabelsFollowSceneFeaturesOnResampledScenes) {
  GRACE_SKIP_WITHOUT_MANNERSDB();
  auto real = ReadMannersDbCsv(testing::MannersDbFile("not_normallized.csv"));
  ASSERT_TRUE(real.ok());
  TwinOptions o;
  o.seed = 2;
  auto t = GenerateTwin(*real, o);
  ASSERT_TRUE(t.ok());
  const auto labels = UncertainClusterLabels(*t);
  const double r = WeakLabelDisagreementCorrelation(*t);
  const double auc = HeldOutLinearAuc(*t, labels);
  std::cout << "resampled twin: weak label vs SceneDisagreement r = " << r << ", held-out linear AUC = " << auc << "\n";
  EXPECT_GT(r, 0.15);
  EXPECT_GT(auc, 0.58);
  EXPECT_LT(auc, 0.85);
}

}  // namespace
}  // namespace grace::data
