// Calibration of the default-size MANNERS-DB+ twin against real MANNERS-DB
// (docs/METHOD.md section 2 bounds). SYNTHETIC data vs real data.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <ctime>

#include "common/data/calibration.h"
#include "common/data/mannersdb.h"
#include "common/data/twin.h"
#include "tests/common/data/test_util.h"

namespace grace::data {
namespace {

struct Case {
  SceneSource source;
  uint64_t seed;
};
class TwinCalibrationTest : public ::testing::TestWithParam<Case> {};

TEST_P(TwinCalibrationTest, DefaultTwinMeetsDesignBounds) {
  GRACE_SKIP_WITHOUT_MANNERSDB();
  auto real = ReadMannersDbCsv(testing::MannersDbFile("not_normallized.csv"));
  ASSERT_TRUE(real.ok()) << real.status().ToString();
  TwinOptions o;  // defaults: 3 x 1,000 scenes
  o.scene_source = GetParam().source;
  o.seed = GetParam().seed;
  // CPU time, not wall time: the build machine is shared.
  const std::clock_t start = std::clock();
  auto twin = GenerateTwin(*real, o);
  const double seconds = static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;
  ASSERT_TRUE(twin.ok()) << twin.status().ToString();
  EXPECT_LT(seconds, 2.0) << "generating the default twin must be fast";
  ASSERT_EQ(twin->scenes.size(), 3000u);
  const TwinCalibration c = CalibrateTwin(*twin, *real);
  std::cout << FormatCalibration(c);
  ASSERT_EQ(c.twin_mean.size(), 8u);
  ASSERT_EQ(c.llm.size(), 5u);
  // 16 per-action checks, mean variance, share, 6 log-variance, 5 presets x 9.
  ASSERT_EQ(c.checks.size(), 16u + 1 + 1 + 6 + 45);
  // Every fitted figure must be met. Predictions are what the twin says
  // without being fitted: most must land within their bound, and the ones
  // that miss are printed (and listed in the README).
  int predictions = 0, missed = 0;
  for (const auto& k : c.checks) {
    EXPECT_TRUE(k.kind == "fitted" || k.kind == "prediction") << k.name;
    if (k.kind == "fitted") {
      // The constants were fitted on resampled real scenes; on generated
      // scenes the fitted figures get 0.06 of slack (llama-3.1-8b's RMSE
      // lands 0.04-0.06 low there), and the per-action means 0.2: the
      // generator's scenes put floor cleaning's consensus lower than real
      // scenes do, so clamping at 1 lifts vacuum_cleaning's mean (+0.124 in
      // generator version 3, +0.159 in version 4, whose contested scenes
      // clamp more; resampled scenes -0.03).
      const bool per_action_mean = k.name.size() > 5 && k.name.compare(k.name.size() - 5, 5, " mean") == 0;
      const double generated_slack = per_action_mean ? 0.2 : 0.06;
      const double bound =
          GetParam().source == SceneSource::kGenerate ? std::max(k.bound, generated_slack) : k.bound;
      EXPECT_LE(std::abs(k.twin - k.target), bound + 1e-12)
          << k.name << ": twin " << k.twin << " vs " << k.source << " " << k.target << " (bound " << bound << ")";
    } else {
      ++predictions;
      if (!k.passed) {
        ++missed;
        std::cout << "prediction missed: " << k.name << " twin " << k.twin << " vs " << k.target << "\n";
      }
    }
  }
  EXPECT_LE(missed, predictions / 8) << "more than 1 in 8 predictions outside their bound";
}

TEST(TwinCalibration, ChecksFailWhenTheTwinIsOff) {
  // A check is |twin - target| <= bound: a value past the bound fails, NaN fails.
  TwinCalibration c;
  AddCheck(c, "a", 1.0, 1.05, 0.1, "fitted", "x");
  AddCheck(c, "b", 1.0, 1.2, 0.1, "prediction", "x");
  AddCheck(c, "c", std::nan(""), 1.0, 0.1, "prediction", "x");
  EXPECT_TRUE(c.checks[0].passed);
  EXPECT_FALSE(c.checks[1].passed);
  EXPECT_FALSE(c.checks[2].passed);
  EXPECT_EQ(CalibrationViolations(c).size(), 2u);
}

INSTANTIATE_TEST_SUITE_P(Sources, TwinCalibrationTest,
                         ::testing::Values(Case{SceneSource::kResampleReal, 1}, Case{SceneSource::kGenerate, 1},
                                           // Seed 1 is the one the constants were fitted on; seed
                                           // 2 checks they were not fitted to its noise.
                                           Case{SceneSource::kResampleReal, 2}),
                         [](const auto& info) {
                           return std::string(info.param.source == SceneSource::kGenerate ? "Generated" : "Resampled") +
                                  "Seed" + std::to_string(info.param.seed);
                         });

// The disagreement table in twin_constants.h is what real MANNERS-DB gives (the
// constants are printed by `grace data calibrate --fit-disagreement`).
TEST(TwinDisagreement, CoefficientsAreTheRidgeFitOnRealMannersDb) {
  GRACE_SKIP_WITHOUT_MANNERSDB();
  auto real = ReadMannersDbCsv(testing::MannersDbFile("not_normallized.csv"));
  ASSERT_TRUE(real.ok());
  const TwinModelParameters p = TwinParameters();
  const DisagreementFit fit = FitDisagreementModel(*real, p.disagreement_ridge_alpha, p.disagreement_log_offset);
  ASSERT_EQ(fit.coefficients.size(), p.disagreement_coefficients.size());
  ASSERT_EQ(fit.feature_mean.size(), p.disagreement_feature_mean.size());
  for (size_t j = 0; j < fit.feature_mean.size(); ++j) {
    EXPECT_NEAR(fit.feature_mean[j], p.disagreement_feature_mean[j], 6e-5) << p.disagreement_features[j];
  }
  for (size_t s = 0; s < fit.coefficients.size(); ++s) {
    for (size_t j = 0; j < fit.coefficients[s].size(); ++j) {
      EXPECT_NEAR(fit.coefficients[s][j], p.disagreement_coefficients[s][j], 6e-4)
          << "slot " << s << " feature " << p.disagreement_features[j];
    }
  }
}

TEST(TwinDisagreement, RidgeFitRecoversAKnownRelationship) {
  // Scenes whose variance is set by one feature (arrow): the fit must find
  // the log ratio on that feature and ~0 elsewhere.
  GRACE_SKIP_WITHOUT_MANNERSDB();
  auto real = ReadMannersDbCsv(testing::MannersDbFile("not_normallized.csv"));
  ASSERT_TRUE(real.ok());
  Dataset ds;
  ds.kind = core::DatasetKind::kMannersDb;
  ds.scenes = real->scenes;
  for (size_t i = 0; i < ds.scenes.size(); ++i) {
    // Two annotators: scores 2/4 (var 2) in arrow scenes, 3/4 (var 0.5) in circle scenes.
    const bool arrow = ds.scenes[i].features[1] >= 0.5;
    for (double s : {arrow ? 2.0 : 3.0, 4.0}) {
      Annotation a;
      a.scene_index = static_cast<int>(i);
      a.scores.assign(8, s);
      ds.annotations.push_back(a);
    }
  }
  const DisagreementFit fit = FitDisagreementModel(ds, 1e-9, 0.0);
  for (int slot = 0; slot < 8; ++slot) {
    EXPECT_NEAR(fit.coefficients[slot][1], std::log(2.0 / 0.5), 1e-6);
    EXPECT_NEAR(fit.intercept[slot], std::log(0.5), 1e-6);
    for (int j : {0, 2, 3, 4, 5, 6, 7, 9, 10, 11}) EXPECT_NEAR(fit.coefficients[slot][j], 0.0, 1e-6) << j;
  }
}

TEST(UncertainCluster, RealMannersDbShare) {
  GRACE_SKIP_WITHOUT_MANNERSDB();
  auto real = ReadMannersDbCsv(testing::MannersDbFile("not_normallized.csv"));
  ASSERT_TRUE(real.ok());
  // scikit-learn KMeans(2, n_init=20) on the same variance vectors gives
  // 0.383 (287 of 750 scenes uncertain).
  EXPECT_NEAR(UncertainClusterShare(*real), 0.383, 0.01);
}

}  // namespace
}  // namespace grace::data
