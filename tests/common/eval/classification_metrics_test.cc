#include "common/eval/classification_metrics.h"

#include <cmath>

#include <gtest/gtest.h>

namespace grace::eval {
namespace {

TEST(ClassificationMetricsTest, HandComputedValues) {
  // truth:     0 0 0 0 0 0 1 1 1 1
  // predicted: 0 0 0 0 1 1 1 1 1 0
  // class 0: tp 4, fn 2, fp 1 -> recall 4/6, precision 4/5, F1 8/11
  // class 1: tp 3, fn 1, fp 2 -> recall 3/4, precision 3/5, F1 6/9
  const std::vector<int> truth = {0, 0, 0, 0, 0, 0, 1, 1, 1, 1};
  const std::vector<int> pred = {0, 0, 0, 0, 1, 1, 1, 1, 1, 0};
  const ConfusionMatrix cm = Confusion(truth, pred);
  EXPECT_EQ(cm.counts[0][0], 4);
  EXPECT_EQ(cm.counts[0][1], 2);
  EXPECT_EQ(cm.counts[1][0], 1);
  EXPECT_EQ(cm.counts[1][1], 3);
  EXPECT_NEAR(BalancedAccuracy(cm), (4.0 / 6 + 3.0 / 4) / 2, 1e-12);
  EXPECT_NEAR(PrecisionMacro(cm), (4.0 / 5 + 3.0 / 5) / 2, 1e-12);
  EXPECT_NEAR(F1Macro(cm), (8.0 / 11 + 6.0 / 9) / 2, 1e-12);
  EXPECT_NEAR(Accuracy(cm), 0.7, 1e-12);
}

TEST(ClassificationMetricsTest, AllOneClassPredictedFollowsScikitLearn) {
  const std::vector<int> truth = {0, 0, 0, 1};
  const std::vector<int> pred = {0, 0, 0, 0};
  const ConfusionMatrix cm = Confusion(truth, pred);
  EXPECT_NEAR(BalancedAccuracy(cm), 0.5, 1e-12);
  // Class 1 never predicted: precision 0 (zero_division=0), F1 0.
  EXPECT_NEAR(PrecisionMacro(cm), (0.75 + 0.0) / 2, 1e-12);
  EXPECT_NEAR(F1Macro(cm), (2 * 3.0 / (2 * 3 + 1) + 0.0) / 2, 1e-12);
}

TEST(ClassificationMetricsTest, MeanAndPopulationStd) {
  const std::vector<double> v = {0.5, 0.6, 0.7};
  const MeanStd m = MeanAndStd(v);
  EXPECT_NEAR(m.mean, 0.6, 1e-12);
  EXPECT_NEAR(m.std, std::sqrt(0.02 / 3), 1e-12);
}

TEST(ClassificationMetricsTest, BrierAndExpectedCalibrationError) {
  const std::vector<double> p = {0.1, 0.1, 0.9, 0.9, 0.5};
  const std::vector<int> y = {0, 1, 1, 1, 0};
  EXPECT_NEAR(BrierScore(p, y), (0.01 + 0.81 + 0.01 + 0.01 + 0.25) / 5, 1e-12);
  // Bins: [0.1, 0.2): p 0.1, y mean 0.5 -> 2/5 * 0.4; [0.9, 1]: 2/5 * 0.1; [0.5, 0.6): 1/5 * 0.5.
  EXPECT_NEAR(ExpectedCalibrationError(p, y), 0.4 * 0.4 + 0.4 * 0.1 + 0.2 * 0.5, 1e-12);
  // Perfectly calibrated within each bin.
  EXPECT_NEAR(ExpectedCalibrationError(std::vector<double>{0.5, 0.5, 1.0}, std::vector<int>{0, 1, 1}), 0.0, 1e-12);
}

}  // namespace
}  // namespace grace::eval
