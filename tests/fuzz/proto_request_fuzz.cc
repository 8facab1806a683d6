// Client requests as the services receive them: bytes parsed as the proto
// (the first byte picks the message), then the common/api conversions and
// validation every adapter runs -- the orchestrator's PrepareItem for an
// AssessRequest (scene, actions, explanation labels), the autoencoder's
// score lists for both dataset kinds, and an Explain's human scores
// against a scene.
#include <cstdint>

#include "common/api/convert.h"
#include "common/api/scores.h"
#include "grace/v1/autoencoder.pb.h"
#include "grace/v1/orchestrator.pb.h"
#include "services/orchestrator/assess_item.h"

namespace {

using grace::core::DatasetKind;

void Assess(const uint8_t* data, size_t size) {
  grace::v1::AssessRequest request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) return;
  grace::v1::AssessResponse response;
  grace::services::orchestrator::AssessItem item;
  item.request = &request;
  item.response = &response;
  if (grace::services::orchestrator::PrepareItem(&item).ok()) {
    (void)grace::services::orchestrator::ExplanationRequestText(item.scene);
  }
}

void Correct(const uint8_t* data, size_t size) {
  grace::v1::CorrectRequest request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) return;
  for (const auto& in : request.items()) {
    for (DatasetKind kind : {DatasetKind::kMannersDb, DatasetKind::kMannersDbPlus}) {
      (void)grace::api::SlotScoresFromProto(in.llm_scores(), kind, "items[0].llm_scores");
    }
    (void)grace::api::LabelsFromProto(in.explanation().labels(), "items[0].explanation.labels");
  }
}

void ExplainScores(const uint8_t* data, size_t size) {
  grace::v1::ExplainScoresRequest request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) return;
  auto scene = grace::api::SceneFromProtoUnvalidated(request.scene(), "scene");
  if (scene.ok()) (void)grace::api::SlotScoresFromProto(request.human_scores(), *scene, "human_scores");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  switch (data[0] % 3) {
    case 0: Assess(data + 1, size - 1); break;
    case 1: Correct(data + 1, size - 1); break;
    default: ExplainScores(data + 1, size - 1); break;
  }
  return 0;
}
