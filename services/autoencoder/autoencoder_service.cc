#include "services/autoencoder/autoencoder_service.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string_view>

#include "common/api/convert.h"
#include "common/api/model_info.h"
#include "common/api/scores.h"
#include "common/core/explanation.h"
#include "common/ml/nn/whatif.h"
#include "common/rpc/grpc_status.h"
#include "common/rpc/handover_reactor.h"
#include "common/rpc/model_call.h"

namespace grace::services::autoencoder {
namespace {

constexpr std::string_view kService = "autoencoder";

void AddScores(const Eigen::MatrixXf& scores, int row, const std::vector<core::Action>& actions,
               google::protobuf::RepeatedPtrField<grace::v1::ActionScore>* out) {
  out->Reserve(static_cast<int>(actions.size()));
  for (size_t s = 0; s < actions.size(); ++s) {
    auto* score = out->Add();
    score->set_action(api::ActionToProto(actions[s]));
    score->set_score(static_cast<double>(scores(row, static_cast<int>(s))));  // clamped by the model
  }
}

void FillModelInfo(const rpc::Reloadable<ml::GraceModel>::Loaded& loaded, grace::v1::ModelInfo* info) {
  api::ModelDetails details = api::MetadataDetails(loaded.model->metadata());
  details["dataset_kind"] = std::string(core::DatasetKindName(loaded.model->kind()));
  details["slots"] = std::to_string(loaded.model->slot_count());
  details["has_explanations"] = loaded.model->has_explanations() ? "true" : "false";
  api::FillModelInfo("autoencoder", loaded.model->model_id(), loaded.loaded_at_unix_ms, details, info);
}

// A kind mismatch (FAILED_PRECONDITION) names the model to replace.
Status NameModelOnMismatch(const ml::GraceModel& model, Status status) {
  if (status.code() != StatusCode::kFailedPrecondition) return status;
  return status.WithContext("autoencoder model " + model.model_id());
}

// One score vector of a request into row `row` of *out, in the model's slot
// order (api::SlotScoresFromProto checks it against the model's kind), and
// the action given for each slot.
Status ReadModelScores(const api::ActionScores& scores, const ml::GraceModel& model, const std::string& field,
                       Eigen::MatrixXf* out, int row, std::vector<core::Action>* actions) {
  auto parsed = api::SlotScoresFromProto(scores, model.kind(), field);
  if (!parsed.ok()) return NameModelOnMismatch(model, parsed.status());
  actions->resize(static_cast<size_t>(parsed->size()));
  for (int s = 0; s < parsed->size(); ++s) {
    (*out)(row, s) = static_cast<float>((*parsed)[s]);
    (*actions)[static_cast<size_t>(s)] = parsed->action(s);
  }
  return Status::Ok();
}

// The LLM scores and explanation labels of a Correct or Whatif request, one
// row per item.
template <typename Items>
Status ReadCorrectionInputs(const ml::GraceModel& model, const Items& items, Eigen::MatrixXf* scores,
                            Eigen::MatrixXf* labels, std::vector<std::vector<core::Action>>* actions) {
  const int n = items.size();
  scores->resize(n, model.slot_count());
  labels->resize(n, core::kCategoryCount);
  actions->assign(static_cast<size_t>(n), {});
  for (int i = 0; i < n; ++i) {
    const auto& item = items.Get(i);
    const std::string where = "items[" + std::to_string(i) + "]";
    GRACE_RETURN_IF_ERROR(
        ReadModelScores(item.llm_scores(), model, where + ".llm_scores", scores, i, &(*actions)[i]));
    const auto& explanation = item.explanation();
    if (explanation.labels_size() == 0 && !explanation.text().empty()) {
      return InvalidArgument(where +
                             ".explanation has free text only; the autoencoder takes labels (label the text "
                             "with grace.v1.LlmService/LabelExplanation first)");
    }
    GRACE_ASSIGN_OR_RETURN(const core::Labels parsed,
                           api::LabelsFromProto(explanation.labels(), where + ".explanation.labels"));
    for (int c = 0; c < core::kCategoryCount; ++c) (*labels)(i, c) = static_cast<float>(parsed[c]);
  }
  return Status::Ok();
}

std::string_view PoleWord(core::Category category, int pole) {
  const core::CategorySpec& spec = core::Categories()[static_cast<size_t>(category)];
  return pole > 0 ? spec.positive : spec.negative;
}

// Explain and Whatif need a model trained with explanations (GRACE, not AE).
Status RequireExplanations(const ml::GraceModel& model, const std::string& why) {
  if (model.has_explanations()) return Status::Ok();
  return FailedPrecondition("the loaded autoencoder model " + model.model_id() + " (variant " +
                            model.metadata().value("variant", std::string("?")) + ") " + why);
}

}  // namespace

Status CorrectBatch(const ml::GraceModel& model, const grace::v1::CorrectRequest& request,
                    grace::v1::CorrectResponse* response) {
  const int n = request.items_size();
  Eigen::MatrixXf scores, labels;
  std::vector<std::vector<core::Action>> actions;
  GRACE_RETURN_IF_ERROR(ReadCorrectionInputs(model, request.items(), &scores, &labels, &actions));
  response->set_model_id(model.model_id());
  if (n == 0) return Status::Ok();
  const ml::GraceModel::Output out = model.CorrectScenes(scores, labels);
  if (out.scores.rows() != n) return Internal("autoencoder returned no output for " + std::to_string(n) + " rows");
  response->mutable_items()->Reserve(n);
  for (int i = 0; i < n; ++i) {
    auto* item = response->add_items();
    AddScores(out.scores, i, actions[i], item->mutable_corrected_scores());
    if (out.explanations.rows() == n) {
      core::Labels e;
      for (int c = 0; c < core::kCategoryCount; ++c) e[c] = out.explanations(i, c);
      api::LabelsToProto(e, std::nullopt, item->mutable_reconstructed_explanation());
    }
  }
  return Status::Ok();
}

Status ExplainBatch(const ml::GraceModel& model, const grace::v1::ExplainRequest& request,
                    grace::v1::ExplainResponse* response) {
  GRACE_RETURN_IF_ERROR(
      RequireExplanations(model, "has no explanation head; serve a GRACE artifact to generate explanations"));
  const int n = request.items_size();
  Eigen::MatrixXf scores(n, model.slot_count());
  std::vector<std::vector<core::Action>> actions(n);
  for (int i = 0; i < n; ++i) {
    GRACE_RETURN_IF_ERROR(ReadModelScores(request.items(i).human_scores(), model,
                                          "items[" + std::to_string(i) + "].human_scores", &scores, i, &actions[i]));
  }
  response->set_model_id(model.model_id());
  if (n == 0) return Status::Ok();
  const ml::GraceModel::Output out = model.ExplainScenes(scores);
  if (out.scores.rows() != n || out.explanations.rows() != n) {
    return Internal("autoencoder returned no output for " + std::to_string(n) + " rows");
  }
  response->mutable_items()->Reserve(n);
  for (int i = 0; i < n; ++i) {
    auto* item = response->add_items();
    std::array<double, core::kCategoryCount> e;
    for (int c = 0; c < core::kCategoryCount; ++c) e[c] = out.explanations(i, c);
    for (const core::CategoryReading& r : core::ReadExplanation(e)) {
      auto* label = item->add_explanations();
      label->set_category(api::CategoryToProto(r.category));
      label->set_value(r.value);
      label->set_pole(api::PoleOf(r.value));
      label->set_probability(r.probability);
    }
    AddScores(out.scores, i, actions[i], item->mutable_reconstructed_scores());
  }
  return Status::Ok();
}

Status WhatifBatch(const ml::GraceModel& model, const grace::v1::WhatifRequest& request,
                   grace::v1::WhatifResponse* response) {
  GRACE_RETURN_IF_ERROR(
      RequireExplanations(model, "takes no explanation, so no question changes its scores; serve a GRACE artifact"));
  const int n = request.items_size();
  Eigen::MatrixXf scores, labels;
  std::vector<std::vector<core::Action>> actions;
  GRACE_RETURN_IF_ERROR(ReadCorrectionInputs(model, request.items(), &scores, &labels, &actions));
  response->set_model_id(model.model_id());
  if (n == 0) return Status::Ok();
  const std::vector<ml::WhatifResult> results = ml::Whatif(model, scores, labels);
  if (static_cast<int>(results.size()) != n) {
    return Internal("autoencoder returned no what-if output for " + std::to_string(n) + " rows");
  }
  response->mutable_items()->Reserve(n);
  for (int i = 0; i < n; ++i) {
    const ml::WhatifResult& r = results[static_cast<size_t>(i)];
    auto* item = response->add_items();
    AddScores(r.current, 0, actions[i], item->mutable_current_scores());
    for (const ml::WhatifQuestion& q : r.questions) {
      auto* question = item->add_questions();
      question->set_category(api::CategoryToProto(q.category));
      question->set_text(std::string(core::QuestionFor(q.category).text));
      question->set_expected_change(q.expected_change);
      for (const ml::WhatifAnswer& a : q.answers) {
        auto* answer = question->add_answers();
        answer->set_pole(a.pole > 0 ? grace::v1::POLE_POSITIVE : grace::v1::POLE_NEGATIVE);
        answer->set_label(std::string(PoleWord(q.category, a.pole)));
        answer->set_probability(a.probability);
        AddScores(a.scores, 0, actions[i], answer->mutable_scores());
      }
    }
  }
  return Status::Ok();
}

AutoencoderService::AutoencoderService(std::string model_path, rpc::Metrics* metrics)
    : model_(std::move(model_path), &ml::GraceModel::Load,
             [](const ml::GraceModel& m) { return m.model_id(); }, metrics) {}

grpc::ServerUnaryReactor* AutoencoderService::Correct(grpc::CallbackServerContext* context,
                                                      const grace::v1::CorrectRequest* request,
                                                      grace::v1::CorrectResponse* response) {
  // Every handler takes what the thread that started the server built, and
  // hands what it did to the one that shuts it down (TSan, handover_reactor.h).
  const rpc::HandlerScope handler(this);
  return rpc::ServeModelCall(context, model_, limits_, request->items_size(), "items", kService,
                             [&](const ml::GraceModel& m) { return CorrectBatch(m, *request, response); });
}

grpc::ServerUnaryReactor* AutoencoderService::Explain(grpc::CallbackServerContext* context,
                                                      const grace::v1::ExplainRequest* request,
                                                      grace::v1::ExplainResponse* response) {
  const rpc::HandlerScope handler(this);
  return rpc::ServeModelCall(context, model_, limits_, request->items_size(), "items", kService,
                             [&](const ml::GraceModel& m) { return ExplainBatch(m, *request, response); });
}

// Up to 14 forward passes per item (both poles of each open category): the
// same --max-batch-items and --max-inflight as Correct.
grpc::ServerUnaryReactor* AutoencoderService::Whatif(grpc::CallbackServerContext* context,
                                                     const grace::v1::WhatifRequest* request,
                                                     grace::v1::WhatifResponse* response) {
  const rpc::HandlerScope handler(this);
  return rpc::ServeModelCall(context, model_, limits_, request->items_size(), "items", kService,
                             [&](const ml::GraceModel& m) { return WhatifBatch(m, *request, response); });
}

grpc::ServerUnaryReactor* AutoencoderService::GetModelInfo(grpc::CallbackServerContext* context,
                                                           const grace::v1::GetModelInfoRequest*,
                                                           grace::v1::ModelInfo* response) {
  const rpc::HandlerScope handler(this);
  auto* reactor = context->DefaultReactor();
  const auto loaded = model_.current();
  if (loaded) FillModelInfo(*loaded, response);
  reactor->Finish(loaded ? grpc::Status::OK : rpc::ModelNotLoaded(kService));
  return reactor;
}

}  // namespace grace::services::autoencoder
