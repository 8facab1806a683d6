// The gate's calibrators (common/ml/gate/calibration.h): isotonic is
// monotone and fits a known step, Platt recovers known (a, b) from labels
// drawn with them, the JSON round-trips and bad parameters are refused.
#include "common/ml/gate/calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace grace::ml {
namespace {

double Sigmoid(double z) { return 1 / (1 + std::exp(-z)); }
double Logit(double p) { return std::log(p / (1 - p)); }

// n raw probabilities p, uniform in [0.02, 0.98], and labels drawn as
// y ~ Bernoulli(sigmoid(a logit(p) + b)).
void DrawLabels(uint64_t seed, int n, double a, double b, std::vector<double>& p, std::vector<int>& y) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.02, 0.98), v(0, 1);
  for (int i = 0; i < n; ++i) {
    p.push_back(u(rng));
    y.push_back(v(rng) < Sigmoid(a * Logit(p.back()) + b) ? 1 : 0);
  }
}

TEST(Calibration, PlattRecoversKnownParameters) {
  std::vector<double> p;
  std::vector<int> y;
  DrawLabels(5, 40000, 2.0, -0.7, p, y);
  auto c = FitCalibrator(CalibrationMethod::kPlatt, p, y);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_NEAR(c->a, 2.0, 0.08);
  EXPECT_NEAR(c->b, -0.7, 0.06);
  EXPECT_NEAR(c->Apply(0.5), Sigmoid(-0.7), 0.02);
}

// Probabilities that rank scenes the wrong way round (labels drawn with a
// falling map, a = -1.5) must not be calibrated into a map that reverses the
// model's order: the fit serves the raw probability, and an artifact that
// carries a falling Platt map is refused at load.
TEST(Calibration, PlattNeverReversesTheModelsOrder) {
  std::vector<double> p;
  std::vector<int> y;
  DrawLabels(7, 4000, -1.5, 0.0, p, y);
  auto c = FitCalibrator(CalibrationMethod::kPlatt, p, y);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->method, CalibrationMethod::kNone);
  EXPECT_LT(c->Apply(0.3), c->Apply(0.7));
  for (double a : {-1.92, 0.0}) {
    auto loaded = Calibrator::FromJson({{"method", "platt"}, {"params", {{"a", a}, {"b", -2.2}}}});
    ASSERT_FALSE(loaded.ok()) << "a = " << a << " was accepted";
    EXPECT_NE(loaded.status().message().find("calibration.params.a"), std::string::npos) << loaded.status().message();
  }
}

TEST(Calibration, IsotonicIsMonotoneAndFitsAKnownStep) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> p;
  std::vector<int> y;
  for (int i = 0; i < 2000; ++i) {
    p.push_back(u(rng));
    y.push_back(p.back() > 0.6 ? 1 : 0);  // a step at 0.6
  }
  auto c = FitCalibrator(CalibrationMethod::kIsotonic, p, y);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  // Two blocks: all 0 below the step, all 1 above.
  ASSERT_EQ(c->knot_x.size(), 2u);
  EXPECT_EQ(c->knot_y[0], 0.0);
  EXPECT_EQ(c->knot_y[1], 1.0);
  EXPECT_NEAR(c->knot_x[0], 0.3, 0.02);  // the blocks' centres
  EXPECT_NEAR(c->knot_x[1], 0.8, 0.02);
  EXPECT_EQ(c->Apply(0.1), 0.0);
  EXPECT_EQ(c->Apply(0.95), 1.0);
  // Noisy labels: still monotone everywhere.
  std::bernoulli_distribution flip(0.3);
  for (int& v : y) v = flip(rng) ? 1 - v : v;
  c = FitCalibrator(CalibrationMethod::kIsotonic, p, y);
  ASSERT_TRUE(c.ok());
  double last = -1;
  for (int k = 0; k <= 1000; ++k) {
    const double q = c->Apply(k / 1000.0);
    EXPECT_GE(q, last) << "at " << k / 1000.0;
    EXPECT_GE(q, 0.0);
    EXPECT_LE(q, 1.0);
    last = q;
  }
  EXPECT_NEAR(c->Apply(0.2), 0.3, 0.06);
  EXPECT_NEAR(c->Apply(0.9), 0.7, 0.06);
}

TEST(Calibration, NanStaysNanSoTheGateFailsClosed) {
  std::vector<double> p = {0.1, 0.4, 0.6, 0.9};
  std::vector<int> y = {0, 1, 0, 1};
  for (CalibrationMethod m : {CalibrationMethod::kNone, CalibrationMethod::kPlatt, CalibrationMethod::kIsotonic}) {
    auto c = FitCalibrator(m, p, y);
    ASSERT_TRUE(c.ok());
    EXPECT_TRUE(std::isnan(c->Apply(std::nan("")))) << CalibrationMethodName(m);
  }
}

TEST(Calibration, JsonRoundTripsAndBadParametersAreRefused) {
  std::vector<double> p = {0.1, 0.2, 0.4, 0.6, 0.7, 0.9};
  std::vector<int> y = {0, 0, 1, 0, 1, 1};
  for (CalibrationMethod m : {CalibrationMethod::kNone, CalibrationMethod::kPlatt, CalibrationMethod::kIsotonic}) {
    auto c = FitCalibrator(m, p, y);
    ASSERT_TRUE(c.ok());
    auto back = Calibrator::FromJson(c->ToJson());
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    for (double q : {0.0, 0.15, 0.5, 0.77, 1.0}) EXPECT_DOUBLE_EQ(back->Apply(q), c->Apply(q));
  }
  auto bad = Calibrator::FromJson({{"method", "sigmoid"}});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("sigmoid"), std::string::npos);
  bad = Calibrator::FromJson({{"method", "platt"}, {"params", {{"a", 1.0}}}});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("params.b"), std::string::npos);
  bad = Calibrator::FromJson({{"method", "isotonic"}, {"params", {{"x", {0.2, 0.1}}, {"y", {0.0, 1.0}}}}});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("out of order"), std::string::npos);
}

TEST(Calibration, FitRefusesOneClassAndBadInput) {
  EXPECT_FALSE(FitCalibrator(CalibrationMethod::kPlatt, std::vector<double>{0.1, 0.2}, std::vector<int>{1, 1}).ok());
  EXPECT_FALSE(FitCalibrator(CalibrationMethod::kPlatt, std::vector<double>{0.1, 1.2}, std::vector<int>{0, 1}).ok());
  EXPECT_FALSE(FitCalibrator(CalibrationMethod::kIsotonic, std::vector<double>{0.1}, std::vector<int>{0, 1}).ok());
}

TEST(Calibration, QuantileInterpolatesAsNumpy) {
  EXPECT_DOUBLE_EQ(Quantile({3, 1, 2, 4}, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(Quantile({3, 1, 2, 4}, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(Quantile({3, 1, 2, 4}, 1.0), 4.0);
  EXPECT_DOUBLE_EQ(Quantile({0, 10}, 0.25), 2.5);
}

}  // namespace
}  // namespace grace::ml
