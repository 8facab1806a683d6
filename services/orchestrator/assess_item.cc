#include "services/orchestrator/assess_item.h"

#include "common/api/convert.h"
#include "common/api/scores.h"

namespace grace::services::orchestrator {

void AssessItem::Reset() {
  status = Status::Ok();
  response->Clear();
  actions.clear();
  llm_scores = core::SlotScores();
  explanation.Clear();
  gate_features.clear();
  explanation_source = grace::v1::EXPLANATION_SOURCE_REQUEST;
  memory_ids.clear();
}

namespace {

// Code points of UTF-8 text (protobuf has checked it is UTF-8): every byte
// that does not continue a sequence starts one.
size_t CodePoints(std::string_view text) {
  size_t n = 0;
  for (unsigned char c : text) n += (c & 0xC0) != 0x80;
  return n;
}

}  // namespace

Status PrepareItem(AssessItem* item, const ItemLimits& limits) {
  const grace::v1::AssessRequest& request = *item->request;
  if (!request.has_scene()) return InvalidArgument("scene is missing");
  if (request.scene().scene_id().size() > limits.max_scene_id_bytes) {
    return InvalidArgument("scene.scene_id is " + std::to_string(request.scene().scene_id().size()) +
                           " bytes; at most " + std::to_string(limits.max_scene_id_bytes) +
                           " (--max-scene-id-bytes, GRACE_MAX_SCENE_ID_BYTES)");
  }
  if (const size_t chars = CodePoints(request.explanation().text()); chars > limits.max_explanation_chars) {
    return InvalidArgument("explanation.text is " + std::to_string(chars) + " characters; at most " +
                           std::to_string(limits.max_explanation_chars) +
                           " (--max-explanation-chars, GRACE_MAX_EXPLANATION_CHARS)");
  }
  GRACE_ASSIGN_OR_RETURN(item->scene, api::SceneFromProto(request.scene(), "scene"));
  item->llm_scores = core::SlotScores::For(item->scene);
  if (request.actions_size() == 0) {
    item->actions = item->llm_scores.actions();
  } else {
    GRACE_ASSIGN_OR_RETURN(item->actions, api::SceneActionsFromProto(request.actions(), item->scene, "actions"));
  }
  if (item->has_labels()) {
    GRACE_RETURN_IF_ERROR(api::CanonicalLabels(request.explanation().labels(), "explanation.labels",
                                               api::LabelProbability::kFromValue, &item->explanation));
  }
  return Status::Ok();
}

std::string ExplanationRequestText(const core::Scene& scene) {
  // One question per explanation category (core::Categories() order), so an
  // answer maps onto the labels the autoencoder takes.
  std::string text = "People would likely disagree about how appropriate the robot's actions are in this scene";
  if (!scene.id.empty()) text += " (" + scene.id + ")";
  text +=
      ". Please say why you would score them as you do: are the people busy or available, is it dangerous or "
      "safe, is the robot facing the people or not, is the working area small or big, is the robot capable of "
      "the task, is it too close or far enough, is the room crowded or empty? Then send the scene again with "
      "your answer as the explanation (labels or free text).";
  return text;
}

}  // namespace grace::services::orchestrator
