// Which calibration of the gate's P(uncertain) works best (issue 14,
// point 3), measured on out-of-fold predictions: each calibrator is fitted
// on k-1 folds of them and scored on the k-th (cross-fitting), so no
// prediction is scored by a map fitted on its own label.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/core/status.h"
#include "common/eval/nested_cv.h"
#include "common/ml/gate/calibration.h"

namespace grace::eval {

struct CalibrationRow {
  ml::CalibrationMethod method;
  double brier = 0;
  double ece = 0;  // 10 equal-width bins
};

// One row per method (none, platt, isotonic), in that order. p: raw
// out-of-fold P(uncertain); y: weak labels.
StatusOr<std::vector<CalibrationRow>> CompareCalibrations(std::span<const double> p, std::span<const int> y,
                                                          int folds = 5, uint64_t seed = 0);

// The same on a nested CV's outer test folds pooled (every scene predicted
// once, by the winner fitted without it). y: the labels the CV ran on.
StatusOr<std::vector<CalibrationRow>> CompareCalibrations(const NestedCvResult& cv, std::span<const int> y,
                                                          uint64_t seed = 0);

// {"none": {"brier": .., "ece": ..}, "platt": {...}, "isotonic": {...}}
nlohmann::json CalibrationRowsJson(std::span<const CalibrationRow> rows);

}  // namespace grace::eval
