#include "common/eval/regression_metrics.h"

#include <cmath>

#include <gtest/gtest.h>

namespace grace::eval {
namespace {

TEST(RegressionMetricsTest, KnownValues) {
  const std::vector<double> t = {1, 2, 3, 4, 5};
  const std::vector<double> p = {2, 2, 4, 4, 6};
  // errors 1,0,1,0,1 -> mse 0.6
  EXPECT_NEAR(Rmse(t, p), std::sqrt(0.6), 1e-12);
  // numpy: np.corrcoef(t,p)[0,1] = 0.944911182523068
  EXPECT_NEAR(Pearson(t, p), 0.944911182523068, 1e-12);
  // CCC: mean_t 3, mean_p 3.6, var_t 2, var_p 2.24, cov 2
  // 2*2 / (2 + 2.24 + 0.36) = 0.869565217391304
  EXPECT_NEAR(Concordance(t, p), 4.0 / 4.6, 1e-12);
}

TEST(RegressionMetricsTest, PerfectAndShifted) {
  const std::vector<double> t = {1, 3, 2, 5};
  std::vector<double> shifted = t;
  for (double& x : shifted) x += 1.0;
  EXPECT_DOUBLE_EQ(Rmse(t, t), 0.0);
  EXPECT_NEAR(Pearson(t, shifted), 1.0, 1e-12);
  EXPECT_LT(Concordance(t, shifted), 1.0);  // CCC penalises the bias, PCC does not
  EXPECT_NEAR(Concordance(t, t), 1.0, 1e-12);
  const std::vector<double> constant = {3, 3, 3, 3};
  EXPECT_EQ(Pearson(t, constant), 0.0);
}

TEST(RegressionMetricsTest, AccumulatorFoldsAndPooling) {
  RegressionAccumulator acc;
  acc.BeginFold();
  acc.Add(1, 2);  // fold rmse 1
  acc.Add(3, 4);
  acc.BeginFold();
  acc.Add(2, 5);  // fold rmse 3
  const RegressionScores s = acc.Scores();
  EXPECT_EQ(s.folds, 2);
  EXPECT_EQ(s.pairs, 3);
  EXPECT_NEAR(s.rmse, 2.0, 1e-12);
  EXPECT_NEAR(s.rmse_std, 1.0, 1e-12);
  EXPECT_NEAR(s.pcc, Pearson(std::vector<double>{1, 3, 2}, std::vector<double>{2, 4, 5}), 1e-12);
}

}  // namespace
}  // namespace grace::eval
