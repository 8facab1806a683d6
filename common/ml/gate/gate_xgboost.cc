// Random forest and gradient boosting, both with xgboost (gbtree,
// binary:logistic, exact tree method, one thread per booster: parallelism is
// across folds and candidates).
//   RF = xgboost's random-forest mode: one boosting round of num_parallel_tree
//        trees, learning rate 1, row subsample and per-node column sampling;
//        balanced class weights as per-row weights.
//   GB = ordinary boosting, n_estimators rounds.
// The booster is saved as xgboost's JSON model text, embedded in the artifact.
// xgboost's prediction buffer belongs to the booster, so predictions on one
// model are serialised with a mutex.
#include <cmath>
#include <cstdio>
#include <mutex>

#include <spdlog/spdlog.h>
#include <xgboost/c_api.h>

#include "common/ml/gate/gate_families.h"

namespace grace::ml::internal {
namespace {

Status XgbError(const char* what) { return Internal(std::string("xgboost ") + what + ": " + XGBGetLastError()); }

struct DMatrix {
  DMatrixHandle h = nullptr;
  ~DMatrix() {
    if (h) XGDMatrixFree(h);
  }
};

StatusOr<std::unique_ptr<DMatrix>> MakeDMatrix(const Eigen::MatrixXd& x) {
  // Row-major float copy.
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> xf = x.cast<float>();
  auto m = std::make_unique<DMatrix>();
  if (XGDMatrixCreateFromMat(xf.data(), x.rows(), x.cols(), std::nanf(""), &m->h) != 0) {
    return XgbError("DMatrix");
  }
  return m;
}

struct XgbSettings {
  bool random_forest = false;
  int n_estimators = 100;
  int max_depth = 6;
  double learning_rate = 0.3;
  double subsample = 1.0;
  double colsample = 1.0;  // per node (RF) or per tree (GB)
  double min_child_weight = 1.0;
  double reg_lambda = 1.0;
};

class Xgboost final : public Classifier {
 public:
  explicit Xgboost(XgbSettings s) : s_(s) {}
  ~Xgboost() override {
    if (booster_) XGBoosterFree(booster_);
  }
  GateFamily family() const override { return s_.random_forest ? GateFamily::kRf : GateFamily::kGb; }

  Status Fit(const Eigen::MatrixXd& x, std::span<const int> y, const FitOptions& options) override {
    GRACE_ASSIGN_OR_RETURN(std::unique_ptr<DMatrix> dm, MakeDMatrix(x));
    std::vector<float> labels(y.begin(), y.end());
    if (XGDMatrixSetFloatInfo((dm)->h, "label", labels.data(), labels.size()) != 0) return XgbError("labels");
    const std::array<double, 2> cw = ClassWeights(y, options.balanced_class_weights);
    if (options.balanced_class_weights) {
      std::vector<float> w(y.size());
      for (size_t i = 0; i < y.size(); ++i) w[i] = static_cast<float>(cw[y[i]]);
      if (XGDMatrixSetFloatInfo((dm)->h, "weight", w.data(), w.size()) != 0) return XgbError("weights");
    }
    if (booster_) XGBoosterFree(booster_);
    booster_ = nullptr;
    if (XGBoosterCreate(&(dm)->h, 1, &booster_) != 0) return XgbError("create");
    auto set = [&](const char* k, const std::string& v) { return XGBoosterSetParam(booster_, k, v.c_str()) == 0; };
    auto num = [](double v) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.17g", v);
      return std::string(buf);
    };
    bool ok = set("booster", "gbtree") && set("objective", "binary:logistic") && set("tree_method", "exact") &&
              set("nthread", "1") && set("verbosity", "0") && set("seed", std::to_string(options.seed % 2147483647)) &&
              set("max_depth", std::to_string(s_.max_depth)) && set("subsample", num(s_.subsample)) &&
              set("min_child_weight", num(s_.min_child_weight)) && set("reg_lambda", num(s_.reg_lambda));
    int rounds = s_.n_estimators;
    if (s_.random_forest) {
      ok = ok && set("num_parallel_tree", std::to_string(s_.n_estimators)) && set("eta", "1") &&
           set("colsample_bynode", num(s_.colsample));
      rounds = 1;
    } else {
      ok = ok && set("eta", num(s_.learning_rate)) && set("colsample_bytree", num(s_.colsample));
    }
    if (!ok) return XgbError("parameters");
    for (int it = 0; it < rounds; ++it) {
      if (XGBoosterUpdateOneIter(booster_, it, (dm)->h) != 0) return XgbError("training");
    }
    return Status::Ok();
  }

  std::vector<double> PredictProbability(const Eigen::MatrixXd& x) const override {
    std::vector<double> out(x.rows(), 0.5);
    StatusOr<std::unique_ptr<DMatrix>> dm = MakeDMatrix(x);
    if (!dm.ok() || booster_ == nullptr) {
      spdlog::error("xgboost predict: {}", dm.ok() ? "model not trained" : dm.status().ToString());
      return out;
    }
    std::lock_guard<std::mutex> lock(mu_);
    const bst_ulong* shape = nullptr;
    bst_ulong dim = 0;
    const float* result = nullptr;
    const char* config = R"({"type": 0, "training": false, "iteration_begin": 0, "iteration_end": 0, "strict_shape": false})";
    if (XGBoosterPredictFromDMatrix(booster_, (*dm)->h, config, &shape, &dim, &result) != 0) {
      spdlog::error("xgboost predict: {}", XGBGetLastError());
      return out;
    }
    for (Eigen::Index i = 0; i < x.rows(); ++i) out[i] = result[i];
    return out;
  }

  nlohmann::json SavePayload() const override {
    std::lock_guard<std::mutex> lock(mu_);
    bst_ulong len = 0;
    const char* data = nullptr;
    std::string text;
    if (booster_ && XGBoosterSaveModelToBuffer(booster_, R"({"format": "json"})", &len, &data) == 0) {
      text.assign(data, len);
    }
    int major = 0, minor = 0, patch = 0;
    XGBoostVersion(&major, &minor, &patch);
    return {{"library", "xgboost"},
            {"library_version", std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(patch)},
            {"format", "json"},
            {"model", text}};
  }

  Status LoadPayload(const nlohmann::json& payload, int feature_count) override {
    GRACE_RETURN_IF_ERROR(RequireKeys(payload, {"model"}, "xgboost payload"));
    if (!payload["model"].is_string() || payload["model"].get_ref<const std::string&>().empty()) {
      return InvalidArgument("xgboost payload: 'model' must be the booster's JSON text");
    }
    const std::string& text = payload["model"].get_ref<const std::string&>();
    if (booster_) XGBoosterFree(booster_);
    booster_ = nullptr;
    if (XGBoosterCreate(nullptr, 0, &booster_) != 0) return XgbError("create");
    if (XGBoosterLoadModelFromBuffer(booster_, text.data(), text.size()) != 0) return XgbError("loading model");
    XGBoosterSetParam(booster_, "nthread", "1");
    bst_ulong features = 0;
    if (XGBoosterGetNumFeature(booster_, &features) != 0) return XgbError("feature count");
    if (static_cast<int>(features) != feature_count) {
      return InvalidArgument("xgboost model has " + std::to_string(features) + " features, expected " +
                             std::to_string(feature_count));
    }
    return Status::Ok();
  }

 private:
  XgbSettings s_;
  BoosterHandle booster_ = nullptr;
  mutable std::mutex mu_;
};

}  // namespace

StatusOr<std::unique_ptr<Classifier>> MakeXgboost(const HyperParams& params, bool random_forest) {
  ParamReader r(random_forest ? "rf" : "gb", params);
  XgbSettings s;
  s.random_forest = random_forest;
  s.n_estimators = r.Integer("n_estimators", 100, 1, 5000);
  s.max_depth = r.Integer("max_depth", random_forest ? 8 : 3, 1, 30);
  s.subsample = r.Number("subsample", random_forest ? 0.632 : 1.0, 0.05, 1.0);
  s.min_child_weight = r.Number("min_child_weight", 1.0, 0.0, 1e4);
  s.reg_lambda = r.Number("reg_lambda", 1.0, 0.0, 1e4);
  if (random_forest) {
    s.colsample = r.Number("colsample_bynode", 0.2, 0.01, 1.0);
  } else {
    s.learning_rate = r.Number("learning_rate", 0.1, 1e-5, 1.0);
    s.colsample = r.Number("colsample_bytree", 1.0, 0.01, 1.0);
  }
  GRACE_RETURN_IF_ERROR(r.Finish());
  return std::unique_ptr<Classifier>(new Xgboost(s));
}

}  // namespace grace::ml::internal
