// Calibrating the gate's P(uncertain) (issue 14, point 3). The families'
// raw probabilities come from balanced class weights, oversampling or
// libsvm's Platt fit on a reweighted problem, so they are ranked well but
// are not frequencies: a scene given 0.6 is not uncertain 60% of the time.
// A calibrator is a monotone map fitted on out-of-fold raw probabilities
// (common/eval/gate_training.cc) and stored in the artifact's
// "calibration" field; the predictor applies it to every answer.
//
// Methods:
//   none      p
//   platt     sigmoid(a * logit(p) + b), maximum likelihood (Newton); on
//             logit(p) because every family yields a probability, not all
//             a decision value
//   isotonic  pool-adjacent-violators, then linear interpolation between
//             the blocks' centres (raw mean, label mean) and flat beyond the
//             first and last centre. The interpolation keeps the map strictly
//             increasing inside, so --ask-rate thresholds (a quantile of the
//             calibrated out-of-fold values) do not fall into a tie of
//             hundreds of scenes as a step function would make them.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/core/status.h"

namespace grace::ml {

enum class CalibrationMethod { kNone, kPlatt, kIsotonic };

std::string_view CalibrationMethodName(CalibrationMethod m);
StatusOr<CalibrationMethod> ParseCalibrationMethod(std::string_view name);

struct Calibrator {
  CalibrationMethod method = CalibrationMethod::kNone;
  double a = 1, b = 0;             // platt
  std::vector<double> knot_x, knot_y;  // isotonic: increasing x, non-decreasing y

  double Apply(double p) const;
  // {"method": name, "params": {...}}
  nlohmann::json ToJson() const;
  // Errors name the field: unknown method, a missing or non-finite
  // parameter, knots out of order or outside [0, 1].
  static StatusOr<Calibrator> FromJson(const nlohmann::json& j);
};

// p in [0, 1], y in {0, 1}, same length >= 2 with both classes (else
// INVALID_ARGUMENT naming what is wrong).
StatusOr<Calibrator> FitCalibrator(CalibrationMethod method, std::span<const double> p, std::span<const int> y);

// Quantile (linear between order statistics, numpy's default) of values,
// which need not be sorted; q in [0, 1].
double Quantile(std::vector<double> values, double q);

}  // namespace grace::ml
