// One scene of an Assess, AssessBatch or AssessStream call on its way
// through the routing: the client's request, the answer being written, and
// what validation and the backends have found out so far.
#pragma once

#include <string>
#include <vector>

#include <google/protobuf/repeated_field.h>

#include "common/core/schema.h"
#include "common/core/slot_scores.h"
#include "common/core/status.h"
#include "grace/v1/orchestrator.pb.h"

namespace grace::services::orchestrator {

// What one request may carry, checked before any backend call (a 10 MB
// scene id was copied into every downstream call before).
struct ItemLimits {
  size_t max_scene_id_bytes = 256;
  size_t max_explanation_chars = 4000;  // Unicode code points of explanation.text
};

// request must outlive the item; the answer is written to *response (on
// failure: status set, and response->error once the group is done).
struct AssessItem {
  const grace::v1::AssessRequest* request = nullptr;
  grace::v1::AssessResponse* response = nullptr;
  Status status;

  // Filled by PrepareItem.
  core::Scene scene;
  std::vector<core::Action> actions;  // the ones asked for, in request order (all, slot order, when none given)
  // The LLM's expected score per slot of the scene (the subset asked for
  // first; all of them before a correction).
  core::SlotScores llm_scores;
  // The explanation as the autoencoder gets it and the answer reports it
  // (explanation_used): the seven labels, converted once, from the request's
  // labels or from the LLM's labelling of its free text.
  google::protobuf::RepeatedPtrField<grace::v1::ExplanationLabel> explanation;
  // Interaction (interaction.h): the gate's scaled features (when memory
  // asked for them), where the explanation came from, the memories used.
  std::vector<double> gate_features;
  grace::v1::ExplanationSource explanation_source = grace::v1::EXPLANATION_SOURCE_REQUEST;
  std::vector<std::string> memory_ids;

  // Back to the state before validation (keeps request / response).
  void Reset();
  bool has_labels() const { return request->explanation().labels_size() > 0; }
  bool has_text_only() const { return !has_labels() && !request->explanation().text().empty(); }
  bool has_explanation() const { return has_labels() || has_text_only(); }
};

// Validates one request (scene, actions, explanation labels, the limits)
// into item; the messages name the field ("scene.features[3]", "actions[1]",
// "explanation.labels[0].value", "scene.scene_id") and, for a limit, its flag.
Status PrepareItem(AssessItem* item, const ItemLimits& limits = {});

// The text asking a person to explain, on ROUTE_UNCERTAIN_NEEDS_EXPLANATION.
std::string ExplanationRequestText(const core::Scene& scene);

}  // namespace grace::services::orchestrator
