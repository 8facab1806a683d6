#include "common/ml/gate/gate_artifact.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace grace::ml {

std::vector<std::string> ModelFeatureNames(core::DatasetKind kind) {
  std::vector<std::string> names;
  for (const core::FeatureSpec& f : core::SceneFeatures()) names.emplace_back(f.key);
  if (kind == core::DatasetKind::kMannersDbPlus) {
    for (core::Robot r : core::Robots()) names.push_back("robot_" + std::string(core::RobotName(r)));
  }
  return names;
}

Eigen::MatrixXd ModelFeatureMatrix(std::span<const core::Scene> scenes, core::DatasetKind kind) {
  const int d = core::ModelFeatureCount(kind);
  Eigen::MatrixXd x(static_cast<Eigen::Index>(scenes.size()), d);
  for (size_t s = 0; s < scenes.size(); ++s) {
    const std::vector<double> f = core::ModelFeatures(scenes[s], kind);
    for (int j = 0; j < d; ++j) x(s, j) = f[j];
  }
  return x;
}

Status WriteGateArtifact(const nlohmann::json& artifact, const std::string& path) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return NotFound("cannot write gate artifact " + tmp + ": " + std::strerror(errno));
    out << artifact.dump() << "\n";
    if (!out.good()) return DataLoss("writing gate artifact " + tmp + " failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return Internal("renaming " + tmp + " to " + path + ": " + ec.message());
  return Status::Ok();
}

StatusOr<std::unique_ptr<GatePredictor>> GatePredictor::Load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound("gate artifact " + path + " cannot be opened: " + std::strerror(errno));
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    return DataLoss("gate artifact " + path + " is not valid JSON: " + e.what());
  }
  // FromJson reads types with checks and catches json errors; the family
  // loaders underneath (libsvm, xgboost) may throw their own.
  StatusOr<std::unique_ptr<GatePredictor>> p = DataLoss("unset");
  try {
    p = FromJson(j);
  } catch (const std::exception& e) {
    p = DataLoss(std::string("model could not be loaded: ") + e.what());
  }
  if (!p.ok()) return p.status().WithContext("gate artifact " + path);
  return p;
}

StatusOr<std::unique_ptr<GatePredictor>> GatePredictor::FromJson(const nlohmann::json& j) {
  if (!j.is_object()) return DataLoss("gate artifact is not a JSON object");
  if (!j.contains("artifact_type") || j["artifact_type"] != kGateArtifactType) {
    return FailedPrecondition("not a gate artifact: artifact_type is " +
                              (j.contains("artifact_type") ? j["artifact_type"].dump() : std::string("missing")) +
                              ", expected \"" + kGateArtifactType + "\"");
  }
  if (!j.contains("artifact_version") || !j["artifact_version"].is_number_integer() ||
      j["artifact_version"].get<int>() != kGateArtifactVersion) {
    return FailedPrecondition("unsupported gate artifact_version " +
                              (j.contains("artifact_version") ? j["artifact_version"].dump() : std::string("missing")) +
                              " (this build reads version " + std::to_string(kGateArtifactVersion) + ")");
  }
  for (const char* key : {"model_id", "family", "dataset", "feature_schema", "threshold", "model"}) {
    if (!j.contains(key)) return InvalidArgument(std::string("gate artifact lacks '") + key + "'");
  }
  auto p = std::unique_ptr<GatePredictor>(new GatePredictor());
  try {
    p->model_id_ = j["model_id"].get<std::string>();
    p->family_ = j["family"].get<std::string>();
    const std::string kind = j["dataset"].at("kind").get<std::string>();
    if (kind == core::DatasetKindName(core::DatasetKind::kMannersDb)) {
      p->kind_ = core::DatasetKind::kMannersDb;
    } else if (kind == core::DatasetKindName(core::DatasetKind::kMannersDbPlus)) {
      p->kind_ = core::DatasetKind::kMannersDbPlus;
    } else {
      return InvalidArgument("gate artifact dataset.kind '" + kind + "' is unknown");
    }
    const int expected = core::ModelFeatureCount(p->kind_);
    const int count = j["feature_schema"].at("count").get<int>();
    const auto names = j["feature_schema"].at("names").get<std::vector<std::string>>();
    if (count != expected || static_cast<int>(names.size()) != expected) {
      return InvalidArgument("gate artifact feature_schema has " + std::to_string(count) + " features (" +
                             std::to_string(names.size()) + " names); " + kind + " models take " +
                             std::to_string(expected));
    }
    const std::vector<std::string> want = ModelFeatureNames(p->kind_);
    for (int k = 0; k < expected; ++k) {
      if (names[k] != want[k]) {
        return InvalidArgument("gate artifact feature_schema.names[" + std::to_string(k) + "] is '" + names[k] +
                               "', expected '" + want[k] + "'");
      }
    }
    p->threshold_ = j["threshold"].get<double>();
    if (!(p->threshold_ >= 0 && p->threshold_ <= 1)) {
      return InvalidArgument("gate artifact threshold " + j["threshold"].dump() + " outside [0, 1]");
    }
    if (j.contains("calibration") && !j["calibration"].is_null()) {
      StatusOr<Calibrator> c = Calibrator::FromJson(j["calibration"]);
      if (!c.ok()) return c.status().WithContext("gate artifact");
      p->calibrator_ = std::move(*c);
      if (j["calibration"].contains("oof_p_uncertain_quantiles")) {
        const auto& q = j["calibration"]["oof_p_uncertain_quantiles"];
        if (!q.is_array() || q.size() < 2) {
          return InvalidArgument("gate artifact calibration.oof_p_uncertain_quantiles must be an array of >= 2");
        }
        for (size_t k = 0; k < q.size(); ++k) {
          const double v = q[k].is_number() ? q[k].get<double>() : -1;
          if (!(v >= 0 && v <= 1) || (k > 0 && v < p->oof_quantiles_.back())) {
            return InvalidArgument("gate artifact calibration.oof_p_uncertain_quantiles[" + std::to_string(k) +
                                   "] = " + q[k].dump() + " is not an ascending probability");
          }
          p->oof_quantiles_.push_back(v);
        }
      }
    }
    StatusOr<GateFamily> fam = ParseGateFamily(p->family_);
    if (!fam.ok()) return fam.status().WithContext("gate artifact");
    StatusOr<GateModel> model = GateModel::FromJson(j["model"], expected);
    if (!model.ok()) return model.status().WithContext("gate artifact model");
    if (model->spec().family != *fam) {
      return InvalidArgument("gate artifact family '" + p->family_ + "' but model.family '" +
                             std::string(GateFamilyName(model->spec().family)) + "'");
    }
    p->model_ = std::make_unique<GateModel>(std::move(*model));
  } catch (const nlohmann::json::exception& e) {
    return InvalidArgument(std::string("gate artifact: ") + e.what());
  }
  p->metadata_ = j;
  p->metadata_["model"].erase("payload");
  return p;
}

StatusOr<std::vector<double>> GatePredictor::CheckedPredict(const Eigen::MatrixXd& x) const {
  if (x.cols() != feature_count()) {
    return InvalidArgument("gate model " + model_id_ + " takes " + std::to_string(feature_count()) +
                           " features per scene, got " + std::to_string(x.cols()));
  }
  if (!x.allFinite()) return InvalidArgument("gate input contains NaN or infinity");
  std::vector<double> p = model_->PredictProbability(x);
  for (double& v : p) v = calibrator_.Apply(v);
  return p;
}

StatusOr<GatePredictor::Answer> GatePredictor::CheckedClassify(const Eigen::MatrixXd& x) const {
  if (x.cols() != feature_count()) {
    return InvalidArgument("gate model " + model_id_ + " takes " + std::to_string(feature_count()) +
                           " features per scene, got " + std::to_string(x.cols()));
  }
  if (!x.allFinite()) return InvalidArgument("gate input contains NaN or infinity");
  Answer a;
  a.p_uncertain = model_->PredictProbability(x);
  a.uncertain.resize(a.p_uncertain.size());
  for (size_t i = 0; i < a.p_uncertain.size(); ++i) {
    // NaN is neither >= nor <: uncertain (fail closed); the service refuses it anyway.
    a.uncertain[i] = a.p_uncertain[i] < threshold_ ? 0 : 1;
    a.p_uncertain[i] = calibrator_.Apply(a.p_uncertain[i]);
  }
  return a;
}

std::vector<double> GatePredictor::PredictUncertainProbability(const Eigen::MatrixXd& x) const {
  StatusOr<std::vector<double>> p = CheckedPredict(x);
  return p.ok() ? std::move(*p) : std::vector<double>{};
}

Eigen::MatrixXd GatePredictor::ScaleFeatures(const Eigen::MatrixXd& x) const {
  if (x.cols() != feature_count()) return {};
  return model_->scaler().Apply(x);
}

std::vector<int> GatePredictor::PredictUncertain(const Eigen::MatrixXd& x) const {
  StatusOr<Answer> a = CheckedClassify(x);
  return a.ok() ? std::move(a->uncertain) : std::vector<int>{};
}

}  // namespace grace::ml
