// --ask-rate's threshold (services/orchestrator/ask_rate.h): the 1 - R
// quantile of the gate artifact's out-of-fold distribution, read from the
// gate's GetModelInfo "calibration" detail.
#include "services/orchestrator/ask_rate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <random>

#include <nlohmann/json.hpp>

namespace grace::services::orchestrator {
namespace {

TEST(AskRate, ThresholdIsTheOneMinusRateQuantile) {
  // Quantiles of a uniform distribution on [0, 1] at levels 0, 0.25, .., 1.
  const std::vector<double> q = {0, 0.25, 0.5, 0.75, 1};
  EXPECT_DOUBLE_EQ(*AskRateThreshold(q, 0.5), 0.5);
  EXPECT_DOUBLE_EQ(*AskRateThreshold(q, 0.2), 0.8);
  EXPECT_DOUBLE_EQ(*AskRateThreshold(q, 0.6), 0.4);
  EXPECT_EQ(*AskRateThreshold(q, 1.0), 0.0);
  EXPECT_TRUE(std::isinf(*AskRateThreshold(q, 0.0)));
  EXPECT_FALSE(AskRateThreshold(q, 1.5).ok());
  EXPECT_FALSE(AskRateThreshold(q, std::nan("")).ok());
  EXPECT_FALSE(AskRateThreshold(std::vector<double>{0.5}, 0.5).ok());
}

TEST(AskRate, ThresholdGivesTheRateOnTheDistribution) {
  // 101 quantiles of 5,000 draws of a skewed distribution; the share of
  // fresh draws at or above the threshold is the rate.
  std::mt19937_64 rng(3);
  std::gamma_distribution<double> g(2.0, 1.0);
  auto draw = [&] { const double v = g(rng); return v / (1 + v); };
  std::vector<double> sample(5000);
  for (double& v : sample) v = draw();
  std::sort(sample.begin(), sample.end());
  std::vector<double> q;
  for (int k = 0; k <= 100; ++k) {
    const double pos = k / 100.0 * (sample.size() - 1);
    const size_t lo = static_cast<size_t>(pos);
    const size_t hi = std::min(lo + 1, sample.size() - 1);
    q.push_back(sample[lo] + (pos - lo) * (sample[hi] - sample[lo]));
  }
  for (double rate : {0.1, 0.2, 0.6, 0.9}) {
    const double t = *AskRateThreshold(q, rate);
    int above = 0;
    for (int i = 0; i < 20000; ++i) above += draw() >= t ? 1 : 0;
    EXPECT_NEAR(above / 20000.0, rate, 0.015) << "rate " << rate;
  }
}

TEST(AskRate, QuantilesAreReadFromTheCalibrationDetail) {
  nlohmann::json cal = {{"method", "platt"}, {"oof_p_uncertain_quantiles", {0.1, 0.2, 0.9}}};
  auto q = QuantilesFromCalibrationJson(cal.dump());
  ASSERT_TRUE(q.ok()) << q.status().ToString();
  EXPECT_EQ(*q, (std::vector<double>{0.1, 0.2, 0.9}));
  EXPECT_EQ(QuantilesFromCalibrationJson(nlohmann::json{{"method", "none"}}.dump()).status().code(),
            StatusCode::kNotFound);
  EXPECT_EQ(QuantilesFromCalibrationJson("not json").status().code(), StatusCode::kInvalidArgument);
  cal["oof_p_uncertain_quantiles"] = {0.5, 0.4};
  auto bad = QuantilesFromCalibrationJson(cal.dump());
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("oof_p_uncertain_quantiles[1]"), std::string::npos);
}

}  // namespace
}  // namespace grace::services::orchestrator
