// The gate's model artifact: one versioned, self-describing JSON file
// written by `grace train gate` (common/eval/gate_training.h trains it) and
// loaded by the gate service.
//
// Top-level keys (artifact_version 1):
//   artifact_type "grace.gate", artifact_version, model_id (family + short
//   hash), family, spec, created_by, dataset {kind, source, synthetic,
//   normalized, scenes, annotations, hash}, feature_schema {count, names},
//   weak_labels {...}, hyper_parameters, search {...}, cv_metrics
//   {balanced_accuracy|f1_macro|precision_macro: {mean, std, folds}},
//   threshold, calibration {method, params, ..., oof_p_uncertain_quantiles}
//   (optional: artifacts written before it load uncalibrated), notes [...],
//   model {family, oversample, hyper_parameters,
//   scaler {mean, scale}, payload (the library model: liblinear / libsvm
//   coefficients and support vectors, xgboost JSON model text, KNN rows, MLP
//   weights)}.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "common/core/schema.h"
#include "common/core/status.h"
#include "common/ml/gate/calibration.h"
#include "common/ml/gate/gate_model.h"

namespace grace::ml {

inline constexpr int kGateArtifactVersion = 1;
inline constexpr const char* kGateArtifactType = "grace.gate";

// Feature names of the model input: the 29 snake_case keys, then
// robot_pepper, robot_nao, robot_pr2 for MANNERS-DB+.
std::vector<std::string> ModelFeatureNames(core::DatasetKind kind);

// The model input of each scene, one row per scene: core::ModelFeatures,
// the encoding training and serving share (29 raw features, plus the robot
// one-hot for MANNERS-DB+).
Eigen::MatrixXd ModelFeatureMatrix(std::span<const core::Scene> scenes, core::DatasetKind kind);

Status WriteGateArtifact(const nlohmann::json& artifact, const std::string& path);

// A loaded artifact. All methods are const and safe to call concurrently.
class GatePredictor {
 public:
  // Errors: NOT_FOUND (no file), DATA_LOSS (unreadable / not JSON),
  // FAILED_PRECONDITION (wrong artifact type or version),
  // INVALID_ARGUMENT (unknown family, feature schema mismatch, bad payload).
  static StatusOr<std::unique_ptr<GatePredictor>> Load(const std::string& path);
  static StatusOr<std::unique_ptr<GatePredictor>> FromJson(const nlohmann::json& artifact);

  core::DatasetKind kind() const { return kind_; }
  const std::string& model_id() const { return model_id_; }
  const std::string& family() const { return family_; }
  // Applies to the family's RAW probability (the paper's rule: the
  // classifier's own decision), not to the calibrated one served.
  double threshold() const { return threshold_; }
  const Calibrator& calibrator() const { return calibrator_; }
  // 101 quantiles of the calibrated out-of-fold P(uncertain), ascending;
  // empty for artifacts without calibration.
  const std::vector<double>& oof_quantiles() const { return oof_quantiles_; }
  // The artifact without the model payload.
  const nlohmann::json& metadata() const { return metadata_; }
  int feature_count() const { return core::ModelFeatureCount(kind_); }

  // Rows = scenes, cols = core::ModelFeatureCount(kind()), RAW features (the
  // scaler is applied inside). The calibrated P(uncertain). Returns an empty
  // vector when the column count is wrong or a value is not finite;
  // CheckedPredict says why.
  std::vector<double> PredictUncertainProbability(const Eigen::MatrixXd& x) const;
  StatusOr<std::vector<double>> CheckedPredict(const Eigen::MatrixXd& x) const;
  struct Answer {
    std::vector<double> p_uncertain;  // calibrated
    std::vector<int> uncertain;       // raw probability >= threshold()
  };
  StatusOr<Answer> CheckedClassify(const Eigen::MatrixXd& x) const;
  // The features as the model sees them (after the artifact's scaler): the
  // space where the orchestrator's preference memory compares scenes.
  // Empty when the column count is wrong.
  Eigen::MatrixXd ScaleFeatures(const Eigen::MatrixXd& x) const;
  // raw probability >= threshold()
  std::vector<int> PredictUncertain(const Eigen::MatrixXd& x) const;

 private:
  GatePredictor() = default;
  core::DatasetKind kind_ = core::DatasetKind::kMannersDb;
  std::string model_id_, family_;
  double threshold_ = 0.5;
  Calibrator calibrator_;
  std::vector<double> oof_quantiles_;
  nlohmann::json metadata_;
  std::unique_ptr<GateModel> model_;
};

}  // namespace grace::ml
