// The uncertainty gate's classifier families behind one interface
// (docs/METHOD.md 1.2): fit, predict label / probability, save, load.
//
// A GateModel = feature standardiser (fitted on the training rows only) +
// optional minority oversampling at fit time + one Classifier. Labels are
// 0 (certain) and 1 (uncertain).
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "common/core/status.h"

namespace grace::ml {

enum class GateFamily { kLr, kSvm, kSvmBagging, kRf, kGb, kKnn, kMlp };

// "lr", "svm", "svm_bagging", "rf", "gb", "knn", "mlp".
std::string_view GateFamilyName(GateFamily family);
// Accepts the names above and "svm-bagging".
StatusOr<GateFamily> ParseGateFamily(std::string_view name);
std::span<const GateFamily> AllGateFamilies();

// Hyper-parameters: a JSON object, keys per family (see gate_search.h).
using HyperParams = nlohmann::json;

struct FitOptions {
  uint64_t seed = 0;
  // Scale each class's loss weight by n / (2 n_class) (scikit-learn's
  // class_weight="balanced") where the family supports it.
  bool balanced_class_weights = false;
  // Train calibrated probability outputs where they cost extra (libsvm's
  // Platt scaling runs an internal 5-fold CV). Labels never need it.
  bool probability = false;
};

// A binary classifier on already standardised features.
class Classifier {
 public:
  virtual ~Classifier() = default;
  virtual GateFamily family() const = 0;
  virtual Status Fit(const Eigen::MatrixXd& x, std::span<const int> y, const FitOptions& options) = 0;
  // The family's own decision rule (e.g. the sign of the SVM decision value),
  // the labels the cross-validation scores. By default P(uncertain) > 0.5.
  virtual std::vector<int> PredictLabel(const Eigen::MatrixXd& x) const;
  // P(uncertain) per row.
  virtual std::vector<double> PredictProbability(const Eigen::MatrixXd& x) const = 0;
  // Probability at or above which the row counts as uncertain, chosen so it
  // agrees with PredictLabel where the family allows (SVM: the Platt curve at
  // decision value 0); 0.5 otherwise.
  virtual double ProbabilityThreshold() const { return 0.5; }
  // Whether libraries behind it need serialised calls (xgboost predictions).
  virtual bool ThreadSafePredict() const { return true; }
  virtual nlohmann::json SavePayload() const = 0;
  virtual Status LoadPayload(const nlohmann::json& payload, int feature_count) = 0;
};

// Validates the hyper-parameters (unknown keys, out-of-range values are
// INVALID_ARGUMENT naming the key) and returns an untrained classifier.
StatusOr<std::unique_ptr<Classifier>> MakeClassifier(GateFamily family, const HyperParams& params);

// z = (x - mean) / scale, scale = population std, 1 where a feature is
// constant (as scikit-learn's StandardScaler).
struct Standardizer {
  Eigen::RowVectorXd mean;
  Eigen::RowVectorXd scale;
  static Standardizer Fit(const Eigen::MatrixXd& x);
  Eigen::MatrixXd Apply(const Eigen::MatrixXd& x) const;
  nlohmann::json ToJson() const;
  static StatusOr<Standardizer> FromJson(const nlohmann::json& j, int feature_count);
};

// Indices of the rows plus random duplicates (with replacement) of the
// minority class until both classes have equal counts (imbalanced-learn's
// RandomOverSampler).
std::vector<int> OversampleIndices(std::span<const int> y, uint64_t seed);

// One row of Table I: a family, with or without minority oversampling.
struct GateSpec {
  GateFamily family = GateFamily::kLr;
  bool oversample = false;
  // "svm", "gb_oversampled", ...
  std::string name() const;
  // Families with a class-weight option use balanced weights (LR, SVM, bagged
  // SVM, RF); GB, KNN and MLP have none in scikit-learn and use oversampling.
  bool balanced_class_weights() const;
};
StatusOr<GateSpec> ParseGateSpec(std::string_view name);
// The ten rows, Table I order: lr, rf, svm, svm_bagging, gb, gb_oversampled,
// knn, knn_oversampled, mlp, mlp_oversampled.
std::vector<GateSpec> TableOneSpecs();

class GateModel {
 public:
  // x: raw features (rows = scenes). Fits the standardiser on x, oversamples
  // if the spec says so, fits the classifier.
  static StatusOr<GateModel> Fit(const GateSpec& spec, const HyperParams& params, const Eigen::MatrixXd& x,
                                 std::span<const int> y, const FitOptions& options);
  std::vector<int> PredictLabel(const Eigen::MatrixXd& x) const;
  std::vector<double> PredictProbability(const Eigen::MatrixXd& x) const;
  double threshold() const { return classifier_->ProbabilityThreshold(); }
  const GateSpec& spec() const { return spec_; }
  const HyperParams& params() const { return params_; }
  const Standardizer& scaler() const { return scaler_; }
  const Classifier& classifier() const { return *classifier_; }
  int feature_count() const { return static_cast<int>(scaler_.mean.size()); }

  // {"family", "oversample", "hyper_parameters", "scaler", "payload"}.
  nlohmann::json ToJson() const;
  static StatusOr<GateModel> FromJson(const nlohmann::json& j, int feature_count);

 private:
  GateSpec spec_;
  HyperParams params_;
  Standardizer scaler_;
  std::unique_ptr<Classifier> classifier_;
};

}  // namespace grace::ml
