#include "services/orchestrator/explain.h"

#include <memory>
#include <string>

#include "common/api/convert.h"
#include "common/api/scores.h"

namespace grace::services::orchestrator {
namespace {

// The autoencoder's request: the human scores in the scene's slot order.
StatusOr<std::shared_ptr<BackendCall<AutoencoderExplain>>> ExplainCall(
    const grace::v1::ExplainScoresRequest& request) {
  if (!request.has_scene()) return InvalidArgument("scene is missing");
  GRACE_ASSIGN_OR_RETURN(const core::Scene scene, api::SceneFromProto(request.scene(), "scene"));
  GRACE_ASSIGN_OR_RETURN(const core::SlotScores human,
                         api::SlotScoresFromProto(request.human_scores(), scene, "human_scores"));
  auto call = std::make_shared<BackendCall<AutoencoderExplain>>();
  api::SlotScoresToProto(human, call->request.add_items()->mutable_human_scores());
  return call;
}

}  // namespace

void ExplainScores(Backends& backends, const grace::v1::ExplainScoresRequest& request, const CallScope& scope,
                   grace::v1::ExplainScoresResponse* response, std::function<void(Status)> done) {
  auto call = ExplainCall(request);
  if (!call.ok()) return done(call.status());
  Invoke(backends, scope, std::move(*call),
         [response, done = std::move(done), scene_id = request.scene().scene_id()](auto& answered) {
           if (!answered.status.ok()) return done(answered.status);
           if (answered.response.items_size() != 1) return done(Internal("autoencoder answered no item"));
           response->set_scene_id(scene_id);
           *response->mutable_explanations() = std::move(*answered.response.mutable_items(0)->mutable_explanations());
           response->set_autoencoder_model_id(answered.response.model_id());
           done(Status::Ok());
         });
}

}  // namespace grace::services::orchestrator
