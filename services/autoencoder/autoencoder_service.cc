#include "services/autoencoder/autoencoder_service.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include "common/api/convert.h"
#include "common/api/model_info.h"
#include "common/core/explanation.h"
#include "common/rpc/channel.h"
#include "common/rpc/grpc_status.h"

namespace grace::services::autoencoder {
namespace {

std::string ActionName(core::Action a) { return grace::v1::Action_Name(api::ActionToProto(a)); }

std::string SlotDescription(core::DatasetKind kind, int slot) {
  const core::Action circle = core::SlotAction(kind, slot, true);
  const core::Action arrow = core::SlotAction(kind, slot, false);
  if (circle == arrow) return ActionName(circle);
  return ActionName(circle) + " (circle scenes) or " + ActionName(arrow) + " (arrow scenes)";
}

// The slot an action fills in this kind's score vector, whichever scene
// type it belongs to.
std::optional<int> AnySlot(core::DatasetKind kind, core::Action action) {
  if (auto s = core::ActionSlot(kind, action, true)) return s;
  return core::ActionSlot(kind, action, false);
}

std::string KindName(core::DatasetKind kind) { return std::string(core::DatasetKindName(kind)); }

// When the scores are exactly the actions of a whole scene of the other
// dataset kind (8 MANNERS-DB actions sent to a MANNERS-DB+ model, or 9 to a
// MANNERS-DB one), the request is fine and the deployment is not: the stack
// serves scenes its autoencoder was not trained for. Returns that kind.
std::optional<core::DatasetKind> OtherKindScene(const google::protobuf::RepeatedPtrField<grace::v1::ActionScore>& scores,
                                                core::DatasetKind kind) {
  const core::DatasetKind other = core::OtherKind(kind);
  if (scores.size() != core::ActionSlotCount(other)) return std::nullopt;
  std::array<bool, core::kActionCount + 1> given{};
  for (const auto& s : scores) {
    const int a = static_cast<int>(s.action());
    if (a <= 0 || a > core::kActionCount || given[a]) return std::nullopt;
    given[a] = true;
  }
  for (bool circle : {true, false}) {
    bool all = true;
    for (core::Action a : core::SceneActions(other, circle)) all = all && given[static_cast<int>(a)];
    if (all) return other;
  }
  return std::nullopt;
}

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
  details["dataset_kind"] = KindName(loaded.model->kind());
  details["slots"] = std::to_string(loaded.model->slot_count());
  details["has_explanations"] = loaded.model->has_explanations() ? "true" : "false";
  api::FillModelInfo("autoencoder", loaded.model->model_id(), loaded.loaded_at_unix_ms, details, info);
}

// A kind mismatch (FAILED_PRECONDITION) names the model to replace.
Status NameModelOnMismatch(const ml::GraceModel& model, Status status) {
  if (status.code() != StatusCode::kFailedPrecondition) return status;
  return status.WithContext("autoencoder model " + model.model_id());
}

grpc::Status NotLoaded() {
  return grpc::Status(grpc::StatusCode::UNAVAILABLE, "autoencoder model is not loaded yet (see --model)");
}

}  // namespace

Status ReadSlotScores(const google::protobuf::RepeatedPtrField<grace::v1::ActionScore>& scores,
                      core::DatasetKind kind, const std::string& field, Eigen::MatrixXf* out, int row,
                      std::vector<core::Action>* actions) {
  const int slots = core::ActionSlotCount(kind);
  if (const auto other = OtherKindScene(scores, kind)) {
    return FailedPrecondition(field + " has the " + std::to_string(scores.size()) + " actions of a " +
                              KindName(*other) + " scene, but the loaded autoencoder serves " + KindName(kind) +
                              " scenes (" + std::to_string(slots) + " actions); serve an autoencoder trained for " +
                              KindName(*other) + " scenes (grace up --data real trains one for manners-db, "
                              "--data twin for manners-db-plus)");
  }
  std::array<int, core::kActionCount> given_at;
  given_at.fill(-1);
  actions->assign(slots, core::Action::kUnspecified);
  for (int j = 0; j < scores.size(); ++j) {
    const std::string where = field + "[" + std::to_string(j) + "]";
    GRACE_ASSIGN_OR_RETURN(const core::Action action, api::ActionFromProto(scores[j].action(), where + ".action"));
    const auto slot = AnySlot(kind, action);
    if (!slot) {
      return InvalidArgument(where + ".action is " + ActionName(action) + ", not an action of this " +
                             KindName(kind) + " model");
    }
    if (given_at[*slot] >= 0) {
      const std::string first = field + "[" + std::to_string(given_at[*slot]) + "]";
      if ((*actions)[*slot] == action) {
        return InvalidArgument(where + ".action " + ActionName(action) + " is given twice (also at " + first + ")");
      }
      return InvalidArgument(where + ".action " + ActionName(action) + " and " + first + ".action " +
                             ActionName((*actions)[*slot]) + " fill the same " + KindName(kind) +
                             " slot; give the one the scene has");
    }
    GRACE_RETURN_IF_ERROR(core::ValidateScore(scores[j].score(), where + ".score"));
    given_at[*slot] = j;
    (*actions)[*slot] = action;
    (*out)(row, *slot) = static_cast<float>(scores[j].score());
  }
  for (int s = 0; s < slots; ++s) {
    if (given_at[s] < 0) {
      return InvalidArgument(field + " is missing " + SlotDescription(kind, s) + "; this " + KindName(kind) +
                             " model needs one score for each of its " + std::to_string(slots) + " actions");
    }
  }
  return Status::Ok();
}

Status CorrectBatch(const ml::GraceModel& model, const grace::v1::CorrectRequest& request,
                    grace::v1::CorrectResponse* response) {
  const int n = request.items_size();
  const int slots = model.slot_count();
  Eigen::MatrixXf scores(n, slots);
  Eigen::MatrixXf labels(n, core::kCategoryCount);
  std::vector<std::vector<core::Action>> actions(n);
  for (int i = 0; i < n; ++i) {
    const auto& item = request.items(i);
    const std::string where = "items[" + std::to_string(i) + "]";
    GRACE_RETURN_IF_ERROR(NameModelOnMismatch(
        model, ReadSlotScores(item.llm_scores(), model.kind(), where + ".llm_scores", &scores, i, &actions[i])));
    const auto& explanation = item.explanation();
    if (explanation.labels_size() == 0 && !explanation.text().empty()) {
      return InvalidArgument(where +
                             ".explanation has free text only; the autoencoder takes labels (label the text "
                             "with grace.v1.LlmService/LabelExplanation first)");
    }
    GRACE_ASSIGN_OR_RETURN(const core::Labels parsed,
                           api::LabelsFromProto(explanation.labels(), where + ".explanation.labels"));
    for (int c = 0; c < core::kCategoryCount; ++c) labels(i, c) = static_cast<float>(parsed[c]);
  }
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
  if (!model.has_explanations()) {
    return FailedPrecondition("the loaded autoencoder model " + model.model_id() + " (variant " +
                              model.metadata().value("variant", std::string("?")) +
                              ") has no explanation head; serve a GRACE artifact to generate explanations");
  }
  const int n = request.items_size();
  Eigen::MatrixXf scores(n, model.slot_count());
  std::vector<std::vector<core::Action>> actions(n);
  for (int i = 0; i < n; ++i) {
    GRACE_RETURN_IF_ERROR(NameModelOnMismatch(
        model, ReadSlotScores(request.items(i).human_scores(), model.kind(),
                              "items[" + std::to_string(i) + "].human_scores", &scores, i, &actions[i])));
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

AutoencoderService::AutoencoderService(std::string model_path, rpc::Metrics* metrics)
    : model_(std::move(model_path), &ml::GraceModel::Load,
             [](const ml::GraceModel& m) { return m.model_id(); }, metrics) {}

grpc::ServerUnaryReactor* AutoencoderService::Correct(grpc::CallbackServerContext* context,
                                                      const grace::v1::CorrectRequest* request,
                                                      grace::v1::CorrectResponse* response) {
  auto* reactor = context->DefaultReactor();
  const auto loaded = model_.current();
  reactor->Finish(loaded ? rpc::ToGrpc(CorrectBatch(*loaded->model, *request, response)) : NotLoaded());
  return reactor;
}

grpc::ServerUnaryReactor* AutoencoderService::Explain(grpc::CallbackServerContext* context,
                                                      const grace::v1::ExplainRequest* request,
                                                      grace::v1::ExplainResponse* response) {
  auto* reactor = context->DefaultReactor();
  const auto loaded = model_.current();
  reactor->Finish(loaded ? rpc::ToGrpc(ExplainBatch(*loaded->model, *request, response)) : NotLoaded());
  return reactor;
}

grpc::ServerUnaryReactor* AutoencoderService::GetModelInfo(grpc::CallbackServerContext* context,
                                                           const grace::v1::GetModelInfoRequest*,
                                                           grace::v1::ModelInfo* response) {
  auto* reactor = context->DefaultReactor();
  const auto loaded = model_.current();
  if (loaded) FillModelInfo(*loaded, response);
  reactor->Finish(loaded ? grpc::Status::OK : NotLoaded());
  return reactor;
}

}  // namespace grace::services::autoencoder
