#include "common/ml/nn/grace_model.h"

#include <fstream>
#include <sstream>

#include "common/core/explanation.h"

namespace grace::ml {

nlohmann::json SlotNames(core::DatasetKind kind) {
  nlohmann::json names = nlohmann::json::array();
  for (int s = 0; s < core::ActionSlotCount(kind); ++s) {
    const auto circle = core::SlotAction(kind, s, true);
    const auto arrow = core::SlotAction(kind, s, false);
    std::string name(core::ActionKey(circle));
    if (arrow != circle) {
      name.push_back('|');
      name.append(core::ActionKey(arrow));
    }
    names.push_back(name);
  }
  return names;
}

namespace {
nlohmann::json CategoryNames() {
  nlohmann::json c = nlohmann::json::array();
  for (const auto& spec : core::Categories())
    c.push_back({{"key", spec.key}, {"positive", spec.positive}, {"negative", spec.negative}});
  return c;
}
}  // namespace

GraceModel::GraceModel(core::DatasetKind kind, nn::Autoencoder network, nlohmann::json metadata)
    : kind_(kind), network_(std::move(network)), metadata_(std::move(metadata)) {
  model_id_ = metadata_.value("model_id", "");
}

std::unique_ptr<GraceModel> GraceModel::FromTrained(core::DatasetKind kind, nn::Autoencoder network,
                                                    nlohmann::json metadata) {
  metadata["format"] = kGraceArtifactFormat;
  metadata["version"] = kGraceArtifactVersion;
  metadata["dataset_kind"] = std::string(core::DatasetKindName(kind));
  metadata["slots"] = network.config().slots;
  metadata["actions"] = SlotNames(kind);
  metadata["categories"] = CategoryNames();
  metadata["architecture"] = network.config().ToJson();
  metadata["architecture"]["parameters"] = network.ParameterCount();
  return std::unique_ptr<GraceModel>(new GraceModel(kind, std::move(network), std::move(metadata)));
}

nlohmann::json GraceModel::ToJson() const {
  nlohmann::json j = metadata_;
  j["weights"] = network_.WeightsToJson();
  return j;
}

Status GraceModel::Save(const std::string& path) const {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return Unavailable("cannot write model artifact '" + path + "'");
  out << ToJson().dump(1) << "\n";
  out.close();
  if (!out) return Unavailable("writing model artifact '" + path + "' failed");
  return Status::Ok();
}

namespace {

// The string at artifact[field], or "" when it is missing or not a string
// (json::value throws type_error on a mismatch: "format": 3 aborted grace-ae).
std::string StringField(const nlohmann::json& artifact, const char* field) {
  auto it = artifact.find(field);
  return it != artifact.end() && it->is_string() ? it->get<std::string>() : std::string();
}

}  // namespace

StatusOr<std::unique_ptr<GraceModel>> GraceModel::FromJson(const nlohmann::json& artifact) {
  // The checks below name each bad field; the catch is the backstop, so no
  // artifact (a file is input) can throw out of a load, at start or on SIGHUP.
  try {
    return FromJsonChecked(artifact);
  } catch (const std::exception& e) {
    return DataLoss(std::string("model artifact: ") + e.what());
  }
}

StatusOr<std::unique_ptr<GraceModel>> GraceModel::FromJsonChecked(const nlohmann::json& artifact) {
  if (!artifact.is_object() || StringField(artifact, "format") != kGraceArtifactFormat)
    return DataLoss(std::string("not a GRACE model artifact (format != '") + kGraceArtifactFormat + "')");
  const auto version = artifact.find("version");
  if (version == artifact.end() || !version->is_number_integer() || version->get<int64_t>() != kGraceArtifactVersion)
    return FailedPrecondition("model artifact version " + (version == artifact.end() ? std::string("missing") : version->dump()) +
                              " unsupported (this build reads " + std::to_string(kGraceArtifactVersion) + ")");
  // Fields that serving reads as strings (model_id in every answer, variant
  // in an Explain error) must be strings, or the read would throw per call.
  for (const char* field : {"model_id", "variant"}) {
    auto it = artifact.find(field);
    if (it != artifact.end() && !it->is_string())
      return DataLoss(std::string("model artifact: ") + field + " is " + it->type_name() + ", expected a string");
  }
  core::DatasetKind kind;
  const std::string kind_name = StringField(artifact, "dataset_kind");
  if (kind_name == core::DatasetKindName(core::DatasetKind::kMannersDb)) kind = core::DatasetKind::kMannersDb;
  else if (kind_name == core::DatasetKindName(core::DatasetKind::kMannersDbPlus)) kind = core::DatasetKind::kMannersDbPlus;
  else return DataLoss("model artifact: unknown dataset_kind '" + kind_name + "'");
  if (!artifact.contains("architecture") || !artifact["architecture"].is_object())
    return DataLoss("model artifact: missing architecture object");
  auto config = nn::AeConfig::FromJson(artifact["architecture"]);
  if (!config.ok()) return config.status().WithContext("model artifact");
  if (config->slots != core::ActionSlotCount(kind))
    return DataLoss("model artifact: architecture.slots " + std::to_string(config->slots) + " does not match " +
                    kind_name);
  nn::Autoencoder network(*config);
  if (!artifact.contains("weights")) return DataLoss("model artifact: missing weights");
  GRACE_RETURN_IF_ERROR(network.WeightsFromJson(artifact["weights"]).WithContext("model artifact"));
  nlohmann::json metadata = artifact;
  metadata.erase("weights");
  return std::unique_ptr<GraceModel>(new GraceModel(kind, std::move(network), std::move(metadata)));
}

StatusOr<std::unique_ptr<GraceModel>> GraceModel::Load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound("model artifact '" + path + "' not found or unreadable");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    return DataLoss("model artifact '" + path + "': " + e.what());
  }
  auto model = FromJson(j);
  if (!model.ok()) return model.status().WithContext(path);
  return model;
}

GraceModel::Output GraceModel::Run(float condition, const Eigen::MatrixXf& scores,
                                   const Eigen::MatrixXf* labels) const {
  Output out;
  const int slots = slot_count();
  if (scores.cols() != slots) return out;
  if (labels != nullptr && (labels->cols() != core::kCategoryCount || labels->rows() != scores.rows())) return out;
  const Eigen::Index n = scores.rows();
  const Eigen::MatrixXf s_in = (scores.transpose().array() - 1.0f) * 0.25f;
  Eigen::MatrixXf e_in;
  if (labels != nullptr) e_in = labels->transpose();
  else e_in.setConstant(core::kCategoryCount, n, static_cast<float>(core::kNeutralLabel));
  const Eigen::MatrixXf cond = Eigen::MatrixXf::Constant(1, n, condition);
  Eigen::MatrixXf s_out, e_out;
  network_.Infer(cond, s_in, e_in, &s_out, &e_out);
  out.scores = (s_out.transpose().array() * 4.0f + 1.0f).cwiseMax(1.0f).cwiseMin(5.0f);
  out.explanations = e_out.transpose();
  return out;
}

GraceModel::Output GraceModel::Correct(const Eigen::MatrixXf& llm_scores, const Eigen::MatrixXf& labels) const {
  return Run(0.0f, llm_scores, &labels);
}

GraceModel::Output GraceModel::Explain(const Eigen::MatrixXf& human_scores) const {
  return Run(1.0f, human_scores, nullptr);
}

GraceModel::Output GraceModel::CorrectScenes(const Eigen::MatrixXf& llm_scores, const Eigen::MatrixXf& labels) const {
  if (labels.rows() != llm_scores.rows() || llm_scores.rows() == 0) return {};
  return Correct(llm_scores, labels);
}

GraceModel::Output GraceModel::ExplainScenes(const Eigen::MatrixXf& human_scores) const {
  if (human_scores.rows() == 0) return {};
  return Explain(human_scores);
}

}  // namespace grace::ml
