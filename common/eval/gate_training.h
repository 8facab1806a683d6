// Training the gate's artifact (common/ml/gate/gate_artifact.h) from a
// dataset: weak labels -> (optional) nested CV for honest metrics ->
// randomized search on all scenes -> refit on all scenes with probability
// outputs -> the artifact JSON, with the data's fingerprint and the notes
// that say how it was made.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "common/core/status.h"
#include "common/data/dataset.h"
#include "common/eval/nested_cv.h"
#include "common/ml/gate/calibration.h"
#include "common/ml/gate/gate_model.h"

namespace grace::eval {

// Rows = scenes (Dataset::scenes order): ml::ModelFeatureMatrix, the
// encoding the gate service classifies with.
Eigen::MatrixXd SceneFeatureMatrix(const data::Dataset& dataset);

// FNV-1a 64 over the dataset kind, every scene's model features and every
// annotation's scene index and scores: "fnv1a64:0123456789abcdef".
std::string DatasetHash(const data::Dataset& dataset);

struct TrainGateOptions {
  uint64_t seed = 0;
  NestedCvOptions cv;        // folds, candidates, threads, progress
  bool run_nested_cv = true; // the CV metrics in the artifact; off for quick tests
  int kmeans_restarts = 10;
  // The calibration of P(uncertain) written into the artifact, fitted on
  // out-of-fold raw probabilities (calibration_folds stratified folds, the
  // chosen hyper-parameters). Platt: the lowest Brier score on most rows
  // on real MANNERS-DB and on the twin, and strictly monotone, so
  // --ask-rate's quantile thresholds have no ties; the measured table is in
  // gate_training.cc and the README ("Asking people").
  ml::CalibrationMethod calibration = ml::CalibrationMethod::kPlatt;
  int calibration_folds = 5;
};

// The artifact's "calibration" field: the method and its parameters, what it
// was fitted on, the cross-fitted comparison of all methods on the same
// out-of-fold predictions, and 101 quantiles (0, 1, ..., 100%) of the
// calibrated out-of-fold P(uncertain), from which --ask-rate R takes its
// threshold (the 1 - R quantile).
StatusOr<nlohmann::json> CalibrationJson(ml::CalibrationMethod method, std::span<const double> oof_raw,
                                         std::span<const int> y, int folds, uint64_t seed);

StatusOr<nlohmann::json> TrainGateArtifact(const data::Dataset& dataset, const ml::GateSpec& spec,
                                           const TrainGateOptions& options);

}  // namespace grace::eval
