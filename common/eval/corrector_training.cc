#include "common/eval/corrector_training.h"

#include <cstdio>

#include "common/data/splits.h"
#include "common/eval/regression_metrics.h"
#include "common/eval/score_training.h"
#include "common/ml/nn/dense_kernels.h"

namespace grace::eval {

namespace nn = ml::nn;

std::string TrainingDataHash(const data::Dataset& ds, const LlmScores* llm, const std::vector<int>& annotations) {
  uint64_t h = 1469598103934665603ull;
  auto mix = [&](const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) {
      h ^= b[i];
      h *= 1099511628211ull;
    }
  };
  for (int ai : annotations) {
    const auto& a = ds.annotations[ai];
    const auto& scene = ds.scenes[a.scene_index];
    mix(scene.id.data(), scene.id.size());
    mix(scene.features.data(), sizeof(double) * scene.features.size());
    const int robot = static_cast<int>(scene.robot);
    mix(&robot, sizeof robot);
    mix(a.scores.data(), sizeof(double) * a.scores.size());
    if (a.explanation) mix(a.explanation->data(), sizeof(double) * a.explanation->size());
    if (llm != nullptr && !llm->per_scene[a.scene_index].empty())
      mix(llm->per_scene[a.scene_index].data(), sizeof(double) * llm->per_scene[a.scene_index].size());
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::vector<ml::AnswerSample> AnswerSamples(const ml::GraceModel& model, const data::Dataset& ds, const LlmScores& llm,
                                            const std::vector<int>& annotations) {
  std::vector<int> usable;
  for (int ai : annotations) {
    const auto& a = ds.annotations[static_cast<size_t>(ai)];
    const auto& s = llm.per_scene[static_cast<size_t>(a.scene_index)];
    if (a.explanation && static_cast<int>(s.size()) == model.slot_count()) usable.push_back(ai);
  }
  std::vector<ml::AnswerSample> out;
  if (!model.has_explanations() || usable.empty()) return out;
  Eigen::MatrixXf scores(static_cast<Eigen::Index>(usable.size()), model.slot_count());
  const Eigen::MatrixXf labels =
      Eigen::MatrixXf::Constant(scores.rows(), core::kCategoryCount, static_cast<float>(core::kNeutralLabel));
  for (size_t i = 0; i < usable.size(); ++i) {
    const auto& s = llm.per_scene[static_cast<size_t>(ds.annotations[static_cast<size_t>(usable[i])].scene_index)];
    for (int k = 0; k < model.slot_count(); ++k) scores(static_cast<Eigen::Index>(i), k) = static_cast<float>(s[k]);
  }
  // Position-independent rows: a sample's E' does not depend on its batch neighbours.
  const ml::GraceModel::Output o = model.CorrectScenes(scores, labels);
  if (o.explanations.rows() != scores.rows()) return out;
  for (size_t i = 0; i < usable.size(); ++i) {
    const core::Labels& e = *ds.annotations[static_cast<size_t>(usable[i])].explanation;
    for (int c = 0; c < core::kCategoryCount; ++c) {
      out.push_back({c, static_cast<double>(o.explanations(static_cast<Eigen::Index>(i), c)), core::DecodeLabel(e[c])});
    }
  }
  return out;
}

StatusOr<std::unique_ptr<ml::GraceModel>> TrainCorrector(const data::Dataset& dataset, const LlmScores& llm,
                                                         const TrainAeOptions& options) {
  const Approach approach = options.approach;
  if (!UsesLlm(approach) || approach == Approach::kRawLlm)
    return InvalidArgument("--variant must be an autoencoder (grace, grace+n, ae, vae, dae)");
  const std::vector<int> annotations = Participating(dataset, &llm, approach);
  if (annotations.empty())
    return FailedPrecondition(NeedsExplanations(approach)
                                  ? "no annotation with explanations and LLM scores (GRACE needs explanation labels)"
                                  : "no annotation with LLM scores");
  const auto folds = data::GroupKFold(data::SceneGroups(dataset, annotations), 5, options.seed);
  if (folds.empty()) return FailedPrecondition("fewer than 5 scenes with LLM scores");
  const std::vector<int> train = Pick(annotations, folds[0].train), val = Pick(annotations, folds[0].test);
  EvalOptions eo;
  eo.train = options.train;
  Trained t = TrainOne(dataset, &llm, approach, options.point, train, val, eo, options.seed);
  // Validation metrics of the kept epoch, correction condition.
  const auto pred = Predict(dataset, &llm, approach, &t, train, val);
  RegressionAccumulator acc;
  for (size_t i = 0; i < val.size(); ++i)
    for (int s = 0; s < dataset.slot_count(); ++s) acc.Add(dataset.annotations[val[i]].scores[s], pred[i][s]);
  const RegressionScores sc = acc.Scores();
  const std::string hash = TrainingDataHash(dataset, &llm, annotations);
  nlohmann::json meta;
  meta["model_id"] = std::string(ApproachName(approach)) + "-" + hash.substr(0, 8) + "-s" + std::to_string(options.seed);
  meta["variant"] = std::string(ApproachName(approach));
  meta["synthetic"] = dataset.synthetic || llm.synthetic;
  meta["architecture_notes"] = {
      {"branch_encoders", "phi_score and phi_expl: one dense layer each, width branch_width, ReLU (not in the paper)"},
      {"encoder", "phi_encod: [c; h_score; h_expl] -> 256 -> 64 -> latent, ReLU after each (latent included)"},
      {"decoder", "varphi_decod: [c; h_latent] -> 64 -> 256, ReLU (mirror of the encoder; not in the paper)"},
      {"score_head", "varphi_score: dense to slots, sigmoid (targets are (s-1)/4 in [0,1])"},
      {"explanation_head", "varphi_expl: dense to 7, sigmoid"},
      {"init", "torch.nn.Linear default: kaiming_uniform(a=sqrt(5)), U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for bias"},
      {"loss", "alpha*MSE(S) + (1-alpha)*BCE(E), both means over elements"},
      {"noise", "salt and pepper (p -> 0 or 1, equal odds) on the part the condition reconstructs (+N), on S (DAE)"},
      {"vae", "encoder's last layer gives (mu, logvar); loss MSE + kl_weight * KL per sample; decodes mu at inference"},
      {"conditions", "c0 correction (S_LLM, E_human), c1 explanation generation (S_human, E_noise = 0.5)"}};
  meta["training"] = {{"data", dataset.source},
                      {"data_hash", hash},
                      {"llm", llm.name},
                      {"annotations", annotations.size()},
                      {"train_annotations", train.size()},
                      {"validation_annotations", val.size()},
                      {"validation_split", "GroupKFold(5) fold 0 by scene"},
                      {"dense_kernels", std::string(nn::kernels::Active())},
                      {"options", [&] {
                         auto j = options.train.ToJson();
                         j["lr"] = options.point.lr;
                         j["seed"] = options.seed;
                         return j;
                       }()},
                      {"report", t.report.ToJson()}};
  meta["metrics"] = {{"validation", {{"rmse", sc.rmse}, {"pcc", sc.pcc}, {"ccc", sc.ccc}, {"pairs", sc.pairs}}}};
  auto model = ml::GraceModel::FromTrained(dataset.kind, std::move(*t.ae), std::move(meta));
  if (!model->has_explanations()) return model;
  // The answer calibrations on the validation fold (see the header). The
  // network is final here, so the artifact is written again with them.
  const std::vector<ml::AnswerSample> samples = AnswerSamples(*model, dataset, llm, val);
  nlohmann::json fits = nlohmann::json::object(), reliability = nlohmann::json::object();
  reliability["head"] = ml::AnswerReliability(ml::AnswerCalibration{}, samples);
  auto temperature = ml::FitTemperature(samples);
  auto three_way = ml::FitThreeWay(samples);
  auto record = [&](const char* name, const StatusOr<ml::AnswerCalibration>& fit) {
    if (fit.ok()) {
      fits[name] = fit->ToJson();
      reliability[name] = ml::AnswerReliability(*fit, samples);
    } else {
      fits[name] = {{"error", fit.status().message()}};
    }
  };
  record("temperature", temperature);
  record("three_way", three_way);
  nlohmann::json j = model->ToJson();
  j["answer_calibrations"] = fits;
  j["answer_calibration_reliability"] = reliability;
  return ml::GraceModel::FromJson(j);
}

}  // namespace grace::eval
