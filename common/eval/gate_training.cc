#include "common/eval/gate_training.h"

#include <cstdio>

#include "common/eval/calibration_eval.h"
#include "common/eval/classification_metrics.h"
#include "common/eval/gate_search.h"
#include "common/eval/weak_labels.h"
#include "common/ml/gate/gate_artifact.h"

namespace grace::eval {
namespace {

using ml::FitOptions;
using ml::GateFamily;
using ml::GateModel;
using ml::GateSpec;
using ml::HyperParams;

struct Fnv1a {
  uint64_t h = 1469598103934665603ULL;
  void Bytes(const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ULL;
  }
  void Double(double v) {
    if (v == 0) v = 0;  // -0 and +0 hash alike
    Bytes(&v, sizeof v);
  }
  void Int(int64_t v) { Bytes(&v, sizeof v); }
  void Text(const std::string& s) {
    Int(static_cast<int64_t>(s.size()));
    Bytes(s.data(), s.size());
  }
  std::string Hex(int digits = 16) const {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
    return std::string(buf, digits);
  }
};

std::vector<std::string> Notes(const GateSpec& spec) {
  std::vector<std::string> notes = {
      "Features standardised (z-score, population std) on the training rows only; the scaler is stored here.",
      "Weak labels: k-means++ k=2 on per-scene score variances (ddof=1), certain = lower mean-variance centroid.",
      "Hyper-parameters: randomized search over stratified inner folds scored by balanced accuracy, then refit "
      "on all scenes (the paper does not give its distributions; ours are under search.distributions).",
      "threshold: P(uncertain) >= threshold means uncertain; it equals the family's own decision rule where the "
      "family has one (SVM: Platt curve at decision value 0), else 0.5. It applies to the family's raw "
      "probability, so the label is the paper's rule whatever the calibration.",
      "calibration: the served P(uncertain) is the calibrated one (method and parameters under calibration, "
      "fitted on out-of-fold raw probabilities); calibration.oof_p_uncertain_quantiles set --ask-rate thresholds."};
  switch (spec.family) {
    case GateFamily::kLr:
      notes.push_back("LR: liblinear L2R_LR, balanced class weights, intercept as a regularised bias feature.");
      break;
    case GateFamily::kSvm:
      notes.push_back("SVM: libsvm C-SVC RBF, balanced class weights, Platt-scaled probabilities (libsvm 5-fold).");
      break;
    case GateFamily::kSvmBagging:
      notes.push_back("Bagged SVM: scikit-learn BaggingClassifier(SVC(class_weight='balanced')): n_estimators "
                      "members on int(max_samples * n) rows drawn with replacement, class weights from the whole "
                      "training set; labels by vote (aggregation 'vote', SVC without probabilities) or by the mean "
                      "Platt probability (aggregation 'probability'); probability = mean member Platt "
                      "probability, threshold = mean member threshold (vote) or 0.5 (probability).");
      break;
    case GateFamily::kRf:
      notes.push_back("RF: xgboost random-forest mode (one round of num_parallel_tree trees, eta 1, row subsample, "
                      "colsample_bynode), balanced class weights as row weights.");
      break;
    case GateFamily::kGb:
      notes.push_back("GB: xgboost gbtree boosting, binary:logistic, no class weights.");
      break;
    case GateFamily::kKnn:
      notes.push_back("KNN: brute-force Minkowski neighbours on standardised features; probability = (weighted) "
                      "share of uncertain neighbours.");
      break;
    case GateFamily::kMlp:
      notes.push_back("MLP: ReLU, logistic output, Adam, L2 alpha, scikit-learn MLPClassifier defaults otherwise.");
      break;
  }
  if (spec.oversample) {
    notes.push_back("Minority class randomly oversampled (with replacement) to balance the training rows.");
  }
  return notes;
}

nlohmann::json CvMetricsJson(const NestedCvResult& cv) {
  nlohmann::json j = NestedCvToJson(cv, /*with_folds=*/false);
  return j;
}

}  // namespace

// Which calibration, measured by `grace eval gate` (cross-fitted on the
// outer folds' out-of-fold predictions; Brier / ECE with 10 bins; raw,
// Platt, isotonic):
//   real MANNERS-DB (5x5, Table I's candidates)
//     LR        0.2312 0.2185 0.2185 / 0.1107 0.0251 0.0554
//     RF        0.2286 0.2193 0.2225 / 0.0966 0.0331 0.0423
//     SVM       0.2205 0.2209 0.2222 / 0.0199 0.0274 0.0256
//     SVM (B)   0.2188 0.2180 0.2192 / 0.0533 0.0316 0.0340
//     GB        0.2293 0.2277 0.2311 / 0.0616 0.0410 0.0376
//     GB (Ov)   0.2360 0.2342 0.2372 / 0.1077 0.0543 0.0643
//     KNN       0.2296 0.2335 0.2263 / 0.0676 0.0481 0.0310
//     KNN (Ov)  0.2472 0.2370 0.2295 / 0.1336 0.0108 0.0404
//     MLP       0.2392 0.2251 0.2276 / 0.1116 0.0412 0.0441
//     MLP (Ov)  0.2334 0.2221 0.2253 / 0.1031 0.0366 0.0429
//   SYNTHETIC twin v3 (5x3, 3 candidates)
//     LR        0.2427 0.2305 0.2305 / 0.1114 0.0205 0.0139
//     SVM       0.2278 0.2282 0.2291 / 0.0109 0.0139 0.0156
//     RF        0.2383 0.2275 0.2280 / 0.1071 0.0194 0.0184
// Platt has the lowest Brier on 7 of 10 real rows and the lowest ECE on 6;
// isotonic wins 3 ECE rows and overfits more with 600 training scenes; the
// SVM's own libsvm Platt probabilities are already calibrated (Platt on top
// costs 0.0004 Brier there). Platt is the default (TrainGateOptions), also
// because it is strictly monotone (no ties for --ask-rate thresholds).
StatusOr<nlohmann::json> CalibrationJson(ml::CalibrationMethod method, std::span<const double> oof_raw,
                                         std::span<const int> y, int folds, uint64_t seed) {
  GRACE_ASSIGN_OR_RETURN(std::vector<CalibrationRow> rows, CompareCalibrations(oof_raw, y, folds, seed));
  GRACE_ASSIGN_OR_RETURN(ml::Calibrator calibrator, ml::FitCalibrator(method, oof_raw, y));
  std::vector<double> calibrated(oof_raw.size());
  for (size_t i = 0; i < oof_raw.size(); ++i) calibrated[i] = calibrator.Apply(oof_raw[i]);
  std::vector<double> quantiles;
  for (int q = 0; q <= 100; ++q) quantiles.push_back(ml::Quantile(calibrated, q / 100.0));
  nlohmann::json j = calibrator.ToJson();
  if (calibrator.method != method) {
    j["requested"] = std::string(ml::CalibrationMethodName(method));
    j["note"] = "the fit would have reversed the model's order (its slope was not positive: the out-of-fold "
                "probabilities rank scenes the wrong way round), so the raw probability is served";
  }
  j["fitted_on"] = "raw P(uncertain) of every scene from models fitted on the other folds (" + std::to_string(folds) +
                   " stratified folds, the artifact's hyper-parameters)";
  j["scenes"] = oof_raw.size();
  j["comparison"] = CalibrationRowsJson(rows);
  j["comparison_method"] = "each method fitted on 4/5 of the out-of-fold predictions, scored on the rest; ECE 10 bins";
  j["oof_brier"] = BrierScore(calibrated, y);
  j["oof_ece"] = ExpectedCalibrationError(calibrated, y);
  j["oof_p_uncertain_quantiles"] = quantiles;
  return j;
}

Eigen::MatrixXd SceneFeatureMatrix(const data::Dataset& dataset) {
  return ml::ModelFeatureMatrix(dataset.scenes, dataset.kind);
}

std::string DatasetHash(const data::Dataset& dataset) {
  Fnv1a h;
  h.Text(std::string(core::DatasetKindName(dataset.kind)));
  h.Int(static_cast<int64_t>(dataset.scenes.size()));
  for (const core::Scene& s : dataset.scenes) {
    for (double v : core::ModelFeatures(s, dataset.kind)) h.Double(v);
  }
  h.Int(static_cast<int64_t>(dataset.annotations.size()));
  for (const data::Annotation& a : dataset.annotations) {
    h.Int(a.scene_index);
    for (double v : a.scores) h.Double(v);
  }
  return "fnv1a64:" + h.Hex();
}

StatusOr<nlohmann::json> TrainGateArtifact(const data::Dataset& dataset, const GateSpec& spec,
                                           const TrainGateOptions& options) {
  GRACE_ASSIGN_OR_RETURN(WeakLabels weak, ComputeWeakLabels(dataset, options.kmeans_restarts, options.seed));
  const Eigen::MatrixXd x = SceneFeatureMatrix(dataset);
  const std::vector<int>& y = weak.label;
  NestedCvOptions cv = options.cv;
  cv.seed = options.seed;

  nlohmann::json artifact;
  if (options.run_nested_cv) {
    StatusOr<NestedCvResult> nested = RunNestedCv(spec, x, y, cv);
    if (!nested.ok()) return nested.status().WithContext("nested CV");
    artifact["cv_metrics"] = CvMetricsJson(*nested);
  } else {
    artifact["cv_metrics"] = nullptr;
  }
  std::vector<int> all(y.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  StatusOr<SearchResult> search = RandomSearch(spec, x, y, all, options.seed + 999, cv);
  if (!search.ok()) return search.status().WithContext("hyper-parameter search");
  const HyperParams& best = search->candidates[search->best];

  StatusOr<std::vector<double>> oof = OutOfFoldProbabilities(spec, best, x, y, options.calibration_folds,
                                                             options.seed + 31, cv.threads);
  if (!oof.ok()) return oof.status().WithContext("out-of-fold probabilities for calibration");
  StatusOr<nlohmann::json> calibration =
      CalibrationJson(options.calibration, *oof, y, options.calibration_folds, options.seed + 37);
  if (!calibration.ok()) return calibration.status().WithContext("calibration");

  FitOptions fit;
  fit.seed = options.seed;
  fit.balanced_class_weights = true;
  fit.probability = true;
  StatusOr<GateModel> model = GateModel::Fit(spec, best, x, y, fit);
  if (!model.ok()) return model.status().WithContext("final fit");

  const std::string data_hash = DatasetHash(dataset);
  Fnv1a id;
  id.Text(data_hash);
  id.Text(spec.name());
  id.Text(best.dump());
  id.Int(static_cast<int64_t>(options.seed));
  const std::string family(ml::GateFamilyName(spec.family));

  artifact["artifact_type"] = ml::kGateArtifactType;
  artifact["artifact_version"] = ml::kGateArtifactVersion;
  artifact["model_id"] = spec.name() + "-" + id.Hex(8);
  artifact["family"] = family;
  artifact["spec"] = spec.name();
  artifact["oversample"] = spec.oversample;
  artifact["created_by"] = std::string("grace ") + GRACE_VERSION;
  artifact["seed"] = options.seed;
  artifact["dataset"] = {{"kind", std::string(core::DatasetKindName(dataset.kind))},
                         {"source", dataset.source},
                         {"synthetic", dataset.synthetic},
                         {"normalized", dataset.normalized},
                         {"scenes", dataset.scenes.size()},
                         {"annotations", dataset.annotations.size()},
                         {"hash", data_hash}};
  artifact["feature_schema"] = {{"count", core::ModelFeatureCount(dataset.kind)},
                                {"names", ml::ModelFeatureNames(dataset.kind)}};
  artifact["weak_labels"] = {{"method", "k-means++ k=2 on per-scene score variances (ddof=1)"},
                             {"restarts", options.kmeans_restarts},
                             {"inertia", weak.inertia},
                             {"count", {weak.count[0], weak.count[1]}},
                             {"mean_log_var", {weak.mean_log_var[0], weak.mean_log_var[1]}},
                             {"std_log_var", {weak.std_log_var[0], weak.std_log_var[1]}},
                             {"log_variance_epsilon", kLogVarianceEpsilon}};
  artifact["hyper_parameters"] = best;
  artifact["search"] = {{"method", "randomized"},
                        {"candidates", search->candidates.size()},
                        {"inner_folds", cv.inner_folds},
                        {"outer_folds", options.run_nested_cv ? cv.outer_folds : 0},
                        {"scoring", "balanced_accuracy"},
                        {"distributions", SearchSpaceDescription(spec.family)},
                        {"best_inner_balanced_accuracy", search->mean_scores[search->best]}};
  artifact["threshold"] = model->threshold();
  artifact["calibration"] = std::move(*calibration);
  artifact["notes"] = Notes(spec);
  artifact["model"] = model->ToJson();
  return artifact;
}

}  // namespace grace::eval
