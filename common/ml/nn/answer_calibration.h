// How likely each answer to a category's question is (beyond the paper; used
// by whatif.h). The explanation head's E'_c is trained with BCE against
// labels in {0, 0.5, 1}, so it is not P(yes pole): a person may also answer
// "neither" (their explanation does not mention the category, label 0.5),
// which the head folds in as half a yes. Two remedies, both fitted on
// annotations the network did not fit (TrainCorrector's validation fold):
//
// - temperature: P(+) = sigmoid(logit(E'_c) / T), one T for all categories,
//   fitted on the answers that name a pole; "neither" stays at 0 (the
//   binary view whatif has always taken, only less or more confident);
// - three_way: per category a multinomial logistic regression of the answer
//   (-1 pole, neither, +1 pole) on x = (1, z, |z|), z = logit(E'_c); |z| is
//   there because a head far from 0.5 in either direction means the scene
//   makes the category salient, so it is likely named at all.
//
// The artifact keeps the fit under "answer_calibration" (ToJson / FromJson).
#pragma once

#include <array>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/core/explanation.h"
#include "common/core/status.h"

namespace grace::ml {

struct AnswerProbabilities {
  double positive = 0.5;  // the +1 pole
  double negative = 0.5;  // the -1 pole
  double neither = 0.0;   // label 0.5: not mentioned
};

// One person's answer to one category, with the head's E'_c for that scene.
struct AnswerSample {
  int category = 0;   // 0..6
  double head = 0.5;  // E'_c in [0, 1]
  int answer = 0;     // -1, 0 (neither), +1
};

enum class AnswerCalibrationMethod { kHead, kTemperature, kThreeWay };
const char* AnswerCalibrationMethodName(AnswerCalibrationMethod m);

struct AnswerCalibration {
  AnswerCalibrationMethod method = AnswerCalibrationMethod::kHead;
  double temperature = 1.0;
  // kThreeWay: logits of the +1 and -1 poles against "neither", w . (1, z, |z|).
  std::array<std::array<double, 3>, core::kCategoryCount> w_positive{}, w_negative{};
  int samples = 0;  // annotations x categories the fit saw

  // kHead: P(+) = E'_c clamped to [min_probability, 1 - min_probability],
  // neither 0 (whatif's original rule). kTemperature clamps P(+) the same
  // way; kThreeWay's outcomes come from the fit unclamped (z is clamped).
  AnswerProbabilities Probabilities(int category, double head, double min_probability = 0.02) const;

  nlohmann::json ToJson() const;
  // Errors name the field and value (DataLoss).
  static StatusOr<AnswerCalibration> FromJson(const nlohmann::json& j);
};

// logit of E' clamped to [1e-4, 1 - 1e-4] (a saturated sigmoid stays finite).
double HeadLogit(double head);

// T minimising the binary log-loss of the pole answers (neither skipped).
// FailedPrecondition with fewer than 10 pole answers or if the fit does not
// rank the way the head does (1 / T <= 0).
StatusOr<AnswerCalibration> FitTemperature(std::span<const AnswerSample> samples);
// Newton's method on the multinomial log-likelihood with an L2 penalty l2 on
// the non-intercept weights, per category. FailedPrecondition when a
// category has fewer than 20 samples.
StatusOr<AnswerCalibration> FitThreeWay(std::span<const AnswerSample> samples, double l2 = 1e-2);

// Reliability of a calibration on held-out answers. "binary": P(+ | a pole
// is named) = positive / (positive + negative) in 10 equal-width bins
// against the observed share of +1 among the answers naming a pole, with
// ECE (weights: the bins' pole answers); "neither": predicted P(neither)
// against the observed share of neither (ECE over all answers, 10 bins);
// "brier3": the three-outcome Brier score.
nlohmann::json AnswerReliability(const AnswerCalibration& calibration, std::span<const AnswerSample> samples,
                                 int bins = 10);

}  // namespace grace::ml
