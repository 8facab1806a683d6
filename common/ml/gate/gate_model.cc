#include "common/ml/gate/gate_model.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include "common/ml/gate/gate_families.h"

namespace grace::ml {

namespace {
constexpr std::array<GateFamily, 7> kFamilies = {GateFamily::kLr,  GateFamily::kSvm, GateFamily::kSvmBagging,
                                                 GateFamily::kRf,  GateFamily::kGb,  GateFamily::kKnn,
                                                 GateFamily::kMlp};
}  // namespace

std::string_view GateFamilyName(GateFamily family) {
  switch (family) {
    case GateFamily::kLr: return "lr";
    case GateFamily::kSvm: return "svm";
    case GateFamily::kSvmBagging: return "svm_bagging";
    case GateFamily::kRf: return "rf";
    case GateFamily::kGb: return "gb";
    case GateFamily::kKnn: return "knn";
    case GateFamily::kMlp: return "mlp";
  }
  return "?";
}

StatusOr<GateFamily> ParseGateFamily(std::string_view name) {
  if (name == "svm-bagging") return GateFamily::kSvmBagging;
  for (GateFamily f : kFamilies) {
    if (GateFamilyName(f) == name) return f;
  }
  return InvalidArgument("unknown gate model family '" + std::string(name) +
                         "' (expected lr, svm, svm-bagging, rf, gb, knn or mlp)");
}

std::span<const GateFamily> AllGateFamilies() { return kFamilies; }

StatusOr<std::unique_ptr<Classifier>> MakeClassifier(GateFamily family, const HyperParams& params) {
  if (!params.is_object()) {
    return InvalidArgument(std::string(GateFamilyName(family)) + " hyper-parameters must be a JSON object");
  }
  switch (family) {
    case GateFamily::kLr: return internal::MakeLogisticRegression(params);
    case GateFamily::kSvm: return internal::MakeSvm(params, /*bagging=*/false);
    case GateFamily::kSvmBagging: return internal::MakeSvm(params, /*bagging=*/true);
    case GateFamily::kRf: return internal::MakeXgboost(params, /*random_forest=*/true);
    case GateFamily::kGb: return internal::MakeXgboost(params, /*random_forest=*/false);
    case GateFamily::kKnn: return internal::MakeKnn(params);
    case GateFamily::kMlp: return internal::MakeMlp(params);
  }
  return InvalidArgument("unknown gate family");
}

// --- Standardizer ---------------------------------------------------------

Standardizer Standardizer::Fit(const Eigen::MatrixXd& x) {
  Standardizer s;
  s.mean = x.colwise().mean();
  s.scale = ((x.rowwise() - s.mean).array().square().colwise().mean()).sqrt();
  for (Eigen::Index j = 0; j < s.scale.size(); ++j) {
    // scikit-learn treats near-constant columns as constant.
    if (!(s.scale[j] > 10 * std::numeric_limits<double>::epsilon() * std::max(1.0, std::abs(s.mean[j])))) {
      s.scale[j] = 1.0;
    }
  }
  return s;
}

Eigen::MatrixXd Standardizer::Apply(const Eigen::MatrixXd& x) const {
  return ((x.rowwise() - mean).array().rowwise() / scale.array()).matrix();
}

nlohmann::json Standardizer::ToJson() const {
  return {{"mean", std::vector<double>(mean.data(), mean.data() + mean.size())},
          {"scale", std::vector<double>(scale.data(), scale.data() + scale.size())}};
}

StatusOr<Standardizer> Standardizer::FromJson(const nlohmann::json& j, int feature_count) {
  GRACE_RETURN_IF_ERROR(internal::RequireKeys(j, {"mean", "scale"}, "scaler"));
  Standardizer s;
  try {
    const auto mean = j.at("mean").get<std::vector<double>>();
    const auto scale = j.at("scale").get<std::vector<double>>();
    if (static_cast<int>(mean.size()) != feature_count || static_cast<int>(scale.size()) != feature_count) {
      return InvalidArgument("scaler has " + std::to_string(mean.size()) + " means and " +
                             std::to_string(scale.size()) + " scales, expected " + std::to_string(feature_count));
    }
    s.mean = Eigen::Map<const Eigen::RowVectorXd>(mean.data(), feature_count);
    s.scale = Eigen::Map<const Eigen::RowVectorXd>(scale.data(), feature_count);
  } catch (const nlohmann::json::exception& e) {
    return InvalidArgument(std::string("scaler: ") + e.what());
  }
  for (int k = 0; k < feature_count; ++k) {
    if (!std::isfinite(s.mean[k]) || !(s.scale[k] > 0) || !std::isfinite(s.scale[k])) {
      return InvalidArgument("scaler feature " + std::to_string(k) + " has mean " + std::to_string(s.mean[k]) +
                             " scale " + std::to_string(s.scale[k]));
    }
  }
  return s;
}

std::vector<int> OversampleIndices(std::span<const int> y, uint64_t seed) {
  std::vector<int> by_class[2];
  for (int i = 0; i < static_cast<int>(y.size()); ++i) by_class[y[i] != 0].push_back(i);
  std::vector<int> out(y.size());
  for (int i = 0; i < static_cast<int>(y.size()); ++i) out[i] = i;
  const int minority = by_class[0].size() < by_class[1].size() ? 0 : 1;
  const auto& pool = by_class[minority];
  if (pool.empty()) return out;
  std::mt19937_64 rng(seed ^ 0x6f76657273616d70ULL);
  std::uniform_int_distribution<size_t> pick(0, pool.size() - 1);
  const size_t need = by_class[1 - minority].size() - pool.size();
  for (size_t k = 0; k < need; ++k) out.push_back(pool[pick(rng)]);
  return out;
}

// --- GateSpec -------------------------------------------------------------

std::string GateSpec::name() const {
  return std::string(GateFamilyName(family)) + (oversample ? "_oversampled" : "");
}

bool GateSpec::balanced_class_weights() const {
  return family == GateFamily::kLr || family == GateFamily::kSvm || family == GateFamily::kSvmBagging ||
         family == GateFamily::kRf;
}

StatusOr<GateSpec> ParseGateSpec(std::string_view name) {
  GateSpec spec;
  constexpr std::string_view kSuffix = "_oversampled";
  if (name.size() > kSuffix.size() && name.substr(name.size() - kSuffix.size()) == kSuffix) {
    spec.oversample = true;
    name.remove_suffix(kSuffix.size());
  }
  GRACE_ASSIGN_OR_RETURN(GateFamily f, ParseGateFamily(name));
  spec.family = f;
  return spec;
}

std::vector<GateSpec> TableOneSpecs() {
  return {{GateFamily::kLr, false},  {GateFamily::kRf, false},  {GateFamily::kSvm, false},
          {GateFamily::kSvmBagging, false}, {GateFamily::kGb, false}, {GateFamily::kGb, true},
          {GateFamily::kKnn, false}, {GateFamily::kKnn, true},  {GateFamily::kMlp, false},
          {GateFamily::kMlp, true}};
}

// --- GateModel ------------------------------------------------------------

StatusOr<GateModel> GateModel::Fit(const GateSpec& spec, const HyperParams& params, const Eigen::MatrixXd& x,
                                   std::span<const int> y, const FitOptions& options) {
  if (x.rows() != static_cast<Eigen::Index>(y.size())) {
    return InvalidArgument("gate fit: " + std::to_string(x.rows()) + " rows but " + std::to_string(y.size()) +
                           " labels");
  }
  if (x.rows() < 2) return InvalidArgument("gate fit: need at least 2 rows");
  if (!x.allFinite()) return InvalidArgument("gate fit: features contain NaN or infinity");
  int count[2] = {0, 0};
  for (int label : y) {
    if (label != 0 && label != 1) return InvalidArgument("gate fit: labels must be 0 or 1, got " + std::to_string(label));
    ++count[label];
  }
  if (count[0] == 0 || count[1] == 0) return InvalidArgument("gate fit: training data has only one class");

  GateModel model;
  model.spec_ = spec;
  model.params_ = params;
  GRACE_ASSIGN_OR_RETURN(std::unique_ptr<Classifier> c, MakeClassifier(spec.family, params));
  model.classifier_ = std::move(c);
  model.scaler_ = Standardizer::Fit(x);
  Eigen::MatrixXd z = model.scaler_.Apply(x);
  FitOptions fit = options;
  fit.balanced_class_weights = options.balanced_class_weights && spec.balanced_class_weights();
  if (spec.oversample) {
    const std::vector<int> idx = OversampleIndices(y, options.seed);
    Eigen::MatrixXd zo(idx.size(), z.cols());
    std::vector<int> yo(idx.size());
    for (size_t i = 0; i < idx.size(); ++i) {
      zo.row(i) = z.row(idx[i]);
      yo[i] = y[idx[i]];
    }
    GRACE_RETURN_IF_ERROR(model.classifier_->Fit(zo, yo, fit));
  } else {
    GRACE_RETURN_IF_ERROR(model.classifier_->Fit(z, y, fit));
  }
  return model;
}

std::vector<int> Classifier::PredictLabel(const Eigen::MatrixXd& x) const {
  const std::vector<double> p = PredictProbability(x);
  std::vector<int> out(p.size());
  for (size_t i = 0; i < p.size(); ++i) out[i] = p[i] > 0.5 ? 1 : 0;
  return out;
}

std::vector<int> GateModel::PredictLabel(const Eigen::MatrixXd& x) const {
  return classifier_->PredictLabel(scaler_.Apply(x));
}

std::vector<double> GateModel::PredictProbability(const Eigen::MatrixXd& x) const {
  return classifier_->PredictProbability(scaler_.Apply(x));
}

nlohmann::json GateModel::ToJson() const {
  return {{"family", std::string(GateFamilyName(spec_.family))},
          {"oversample", spec_.oversample},
          {"hyper_parameters", params_},
          {"scaler", scaler_.ToJson()},
          {"payload", classifier_->SavePayload()}};
}

StatusOr<GateModel> GateModel::FromJson(const nlohmann::json& j, int feature_count) {
  GRACE_RETURN_IF_ERROR(internal::RequireKeys(j, {"family", "oversample", "hyper_parameters", "scaler", "payload"},
                                              "gate model"));
  GateModel model;
  if (!j["family"].is_string()) return InvalidArgument("gate model: 'family' must be a string");
  GRACE_ASSIGN_OR_RETURN(GateFamily family, ParseGateFamily(j["family"].get<std::string>()));
  model.spec_.family = family;
  model.spec_.oversample = j["oversample"].is_boolean() && j["oversample"].get<bool>();
  model.params_ = j["hyper_parameters"];
  StatusOr<std::unique_ptr<Classifier>> c = MakeClassifier(family, model.params_);
  if (!c.ok()) return c.status().WithContext("gate model hyper_parameters");
  model.classifier_ = std::move(*c);
  GRACE_ASSIGN_OR_RETURN(Standardizer scaler, Standardizer::FromJson(j["scaler"], feature_count));
  model.scaler_ = std::move(scaler);
  Status st = model.classifier_->LoadPayload(j["payload"], feature_count);
  if (!st.ok()) return st.WithContext(std::string(GateFamilyName(family)) + " payload");
  return model;
}

// --- internal helpers -----------------------------------------------------

namespace internal {

std::array<double, 2> ClassWeights(std::span<const int> y, bool balanced) {
  if (!balanced) return {1.0, 1.0};
  double count[2] = {0, 0};
  for (int label : y) ++count[label != 0];
  const double n = static_cast<double>(y.size());
  return {count[0] > 0 ? n / (2 * count[0]) : 1.0, count[1] > 0 ? n / (2 * count[1]) : 1.0};
}

ParamReader::ParamReader(std::string_view family, const HyperParams& params) : family_(family), params_(params) {}

double ParamReader::Number(const char* key, double fallback, double min, double max) {
  used_.emplace_back(key);
  if (!params_.contains(key)) return fallback;
  const auto& v = params_[key];
  if (!v.is_number()) {
    if (error_.ok()) error_ = InvalidArgument(family_ + " hyper-parameter '" + key + "' must be a number, got " + v.dump());
    return fallback;
  }
  const double d = v.get<double>();
  if (!(d >= min && d <= max)) {
    if (error_.ok()) {
      error_ = InvalidArgument(family_ + " hyper-parameter '" + key + "' = " + v.dump() + " outside [" +
                               std::to_string(min) + ", " + std::to_string(max) + "]");
    }
    return fallback;
  }
  return d;
}

int ParamReader::Integer(const char* key, int fallback, int min, int max) {
  used_.emplace_back(key);
  if (!params_.contains(key)) return fallback;
  const auto& v = params_[key];
  if (!v.is_number_integer()) {
    if (error_.ok()) error_ = InvalidArgument(family_ + " hyper-parameter '" + key + "' must be an integer, got " + v.dump());
    return fallback;
  }
  const long long d = v.get<long long>();
  if (d < min || d > max) {
    if (error_.ok()) {
      error_ = InvalidArgument(family_ + " hyper-parameter '" + key + "' = " + v.dump() + " outside [" +
                               std::to_string(min) + ", " + std::to_string(max) + "]");
    }
    return fallback;
  }
  return static_cast<int>(d);
}

std::string ParamReader::String(const char* key, const std::string& fallback, std::span<const char* const> allowed) {
  used_.emplace_back(key);
  if (!params_.contains(key)) return fallback;
  const auto& v = params_[key];
  if (v.is_string()) {
    const std::string s = v.get<std::string>();
    for (const char* a : allowed) {
      if (s == a) return s;
    }
  }
  if (error_.ok()) {
    std::string list;
    for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
    error_ = InvalidArgument(family_ + " hyper-parameter '" + key + "' = " + v.dump() + " is not one of " + list);
  }
  return fallback;
}

std::vector<int> ParamReader::IntegerList(const char* key, const std::vector<int>& fallback, int min, int max) {
  used_.emplace_back(key);
  if (!params_.contains(key)) return fallback;
  const auto& v = params_[key];
  std::vector<int> out;
  bool ok = v.is_array() && !v.empty();
  if (ok) {
    for (const auto& e : v) {
      if (!e.is_number_integer() || e.get<long long>() < min || e.get<long long>() > max) {
        ok = false;
        break;
      }
      out.push_back(e.get<int>());
    }
  }
  if (!ok) {
    if (error_.ok()) {
      error_ = InvalidArgument(family_ + " hyper-parameter '" + key + "' = " + v.dump() +
                               " must be a non-empty list of integers in [" + std::to_string(min) + ", " +
                               std::to_string(max) + "]");
    }
    return fallback;
  }
  return out;
}

Status ParamReader::Finish() {
  GRACE_RETURN_IF_ERROR(error_);
  for (auto it = params_.begin(); it != params_.end(); ++it) {
    if (std::find(used_.begin(), used_.end(), it.key()) == used_.end()) {
      return InvalidArgument("unknown " + family_ + " hyper-parameter '" + it.key() + "'");
    }
  }
  return Status::Ok();
}

Status RequireKeys(const nlohmann::json& j, std::initializer_list<const char*> keys, std::string_view what) {
  if (!j.is_object()) return InvalidArgument(std::string(what) + " must be a JSON object");
  for (const char* k : keys) {
    if (!j.contains(k)) return InvalidArgument(std::string(what) + " lacks '" + k + "'");
  }
  return Status::Ok();
}

}  // namespace internal
}  // namespace grace::ml
