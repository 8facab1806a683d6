// Answer probabilities for whatif (common/ml/nn/answer_calibration.h): the
// fits recover the distributions the samples were drawn from, the
// reliability table sees an overconfident head, the artifact form round-trips
// and its errors name the field.
#include "common/ml/nn/answer_calibration.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace grace::ml {
namespace {

double Sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

// Heads with logit z ~ N(0, 2); the true answer given z from `truth`.
template <typename Truth>
std::vector<AnswerSample> Draw(int n, uint64_t seed, Truth truth) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 2.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<AnswerSample> out;
  for (int i = 0; i < n; ++i) {
    const int c = i % core::kCategoryCount;
    const double z = normal(rng);
    const AnswerProbabilities p = truth(c, z);
    const double r = u(rng);
    const int answer = r < p.positive ? 1 : r < p.positive + p.negative ? -1 : 0;
    out.push_back({c, Sigmoid(z), answer});
  }
  return out;
}

TEST(AnswerCalibration, HeadRuleIsTheClampedHeadWithoutNeither) {
  const AnswerCalibration head;
  const AnswerProbabilities p = head.Probabilities(3, 0.995);
  EXPECT_DOUBLE_EQ(p.positive, 0.98);
  EXPECT_DOUBLE_EQ(p.negative, 1 - 0.98);
  EXPECT_EQ(p.neither, 0.0);
  EXPECT_DOUBLE_EQ(head.Probabilities(0, 0.3).positive, 0.3);
}

TEST(AnswerCalibration, TemperatureRecoversAnOverconfidentHead) {
  // The truth is sigmoid(z / 2.5): the head (sigmoid(z)) is overconfident.
  const auto samples = Draw(20000, 1, [](int, double z) {
    const double p = Sigmoid(z / 2.5);
    return AnswerProbabilities{p, 1 - p, 0.0};
  });
  auto fit = FitTemperature(samples);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  EXPECT_NEAR(fit->temperature, 2.5, 0.15);
  EXPECT_EQ(fit->samples, 20000);
  const auto before = AnswerReliability(AnswerCalibration{}, samples);
  const auto after = AnswerReliability(*fit, samples);
  EXPECT_GT(before["binary"]["ece"].get<double>(), 0.05);
  EXPECT_LT(after["binary"]["ece"].get<double>(), 0.02);
  EXPECT_LT(after["brier3"].get<double>(), before["brier3"].get<double>());
}

TEST(AnswerCalibration, TemperatureRefusesTooFewOrReversedAnswers) {
  std::vector<AnswerSample> few(30, AnswerSample{0, 0.7, 0});  // all "neither"
  EXPECT_EQ(FitTemperature(few).status().code(), StatusCode::kFailedPrecondition);
  // The answers say the opposite of the head.
  const auto reversed = Draw(2000, 2, [](int, double z) {
    const double p = Sigmoid(-z);
    return AnswerProbabilities{p, 1 - p, 0.0};
  });
  EXPECT_EQ(FitTemperature(reversed).status().code(), StatusCode::kFailedPrecondition);
}

TEST(AnswerCalibration, ThreeWayRecoversNeitherThatFallsWithTheHeadsDistanceFromAHalf) {
  // Named more often when the head is far from 0.5; category 6 is rarely
  // named at all; the pole follows the head.
  auto truth = [](int c, double z) {
    const double named = Sigmoid((c == 6 ? -3.0 : -1.0) + 0.8 * std::abs(z));
    const double pos = Sigmoid(0.7 * z);
    return AnswerProbabilities{named * pos, named * (1 - pos), 1 - named};
  };
  const auto samples = Draw(70000, 3, truth);
  auto fit = FitThreeWay(samples);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  EXPECT_EQ(fit->samples, 70000);
  for (int c : {0, 6}) {
    for (double z : {-3.0, -1.0, 0.0, 1.0, 3.0}) {
      const AnswerProbabilities want = truth(c, z), got = fit->Probabilities(c, Sigmoid(z));
      EXPECT_NEAR(got.positive, want.positive, 0.04) << c << " " << z;
      EXPECT_NEAR(got.negative, want.negative, 0.04) << c << " " << z;
      EXPECT_NEAR(got.neither, want.neither, 0.04) << c << " " << z;
      EXPECT_NEAR(got.positive + got.negative + got.neither, 1.0, 1e-12);
    }
  }
  // The head's rule says "neither" never happens: its neither ECE is the
  // share of neither; the fit's is small.
  const auto head = AnswerReliability(AnswerCalibration{}, samples);
  const auto three = AnswerReliability(*fit, samples);
  EXPECT_GT(head["neither"]["ece"].get<double>(), 0.3);
  EXPECT_LT(three["neither"]["ece"].get<double>(), 0.02);
  EXPECT_LT(three["brier3"].get<double>(), head["brier3"].get<double>());
  // A category with too few samples is refused by name.
  std::vector<AnswerSample> thin(samples.begin(), samples.begin() + 100);
  const auto st = FitThreeWay(thin).status();
  EXPECT_EQ(st.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(st.message().find("human_state"), std::string::npos) << st.message();
}

TEST(AnswerCalibration, JsonRoundTripAndErrorsNameTheField) {
  const auto samples = Draw(7000, 4, [](int, double z) {
    const double p = Sigmoid(z);
    return AnswerProbabilities{0.5 * p, 0.5 * (1 - p), 0.5};
  });
  auto three = FitThreeWay(samples);
  ASSERT_TRUE(three.ok());
  auto back = AnswerCalibration::FromJson(three->ToJson());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->method, AnswerCalibrationMethod::kThreeWay);
  for (double h : {0.1, 0.5, 0.93}) {
    EXPECT_EQ(back->Probabilities(2, h).neither, three->Probabilities(2, h).neither);
    EXPECT_EQ(back->Probabilities(2, h).positive, three->Probabilities(2, h).positive);
  }
  AnswerCalibration t;
  t.method = AnswerCalibrationMethod::kTemperature;
  t.temperature = 1.7;
  auto tb = AnswerCalibration::FromJson(t.ToJson());
  ASSERT_TRUE(tb.ok());
  EXPECT_EQ(tb->temperature, 1.7);

  auto expect_error = [](nlohmann::json j, const std::string& field) {
    const auto r = AnswerCalibration::FromJson(j);
    ASSERT_FALSE(r.ok()) << j.dump();
    EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
    EXPECT_NE(r.status().message().find(field), std::string::npos) << r.status().message();
  };
  expect_error(nlohmann::json::array(), "answer_calibration");
  expect_error({{"method", "platt"}}, "platt");
  expect_error({{"method", "temperature"}, {"temperature", -1}}, "temperature");
  nlohmann::json bad = three->ToJson();
  bad["w_negative"][4][1] = "x";
  expect_error(bad, "w_negative[4][1]");
  bad = three->ToJson();
  bad["w_positive"].erase(0);
  expect_error(bad, "w_positive");
}

}  // namespace
}  // namespace grace::ml
