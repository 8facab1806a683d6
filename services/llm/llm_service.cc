#include "services/llm/llm_service.h"

#include <cmath>

#include "common/api/convert.h"
#include "common/api/model_info.h"
#include "common/rpc/channel.h"
#include "common/rpc/grpc_status.h"

namespace grace::services::llm {
namespace {

grpc::Status Invalid(const std::string& m) { return {grpc::StatusCode::INVALID_ARGUMENT, m}; }

}  // namespace

grpc::Status LlmService::DoScore(const grace::v1::ScoreRequest& request, grace::v1::ScoreResponse* response) {
  if (request.scenes_size() == 0) return Invalid("scenes is empty; give at least one scene to score");
  std::vector<core::Action> actions;
  actions.reserve(request.actions_size());
  for (int j = 0; j < request.actions_size(); ++j) {
    auto a = api::ActionFromProto(request.actions(j), "actions[" + std::to_string(j) + "]");
    if (!a.ok()) return rpc::ToGrpc(a.status());
    actions.push_back(*a);
  }
  std::vector<core::Scene> scenes;
  scenes.reserve(request.scenes_size());
  int64_t items = 0;
  for (int i = 0; i < request.scenes_size(); ++i) {
    auto scene = api::SceneFromProto(request.scenes(i), "scenes[" + std::to_string(i) + "]");
    if (!scene.ok()) return rpc::ToGrpc(scene.status());
    items += actions.empty() ? core::ActionSlotCount(core::KindOf(*scene)) : actions.size();
    scenes.push_back(std::move(*scene));
  }
  if (items > kMaxScoreItems) {
    return Invalid("request has " + std::to_string(items) + " scene-action pairs, at most " +
                   std::to_string(kMaxScoreItems) + " per call; split the batch");
  }
  auto results = scorer_->Score(scenes, actions, {.top_k = !request.omit_top_k()});
  if (!results.ok()) return rpc::ToGrpc(results.status());
  const auto& d = model_;
  response->set_backend(d.backend);
  response->set_model_id(d.model_id);
  response->set_template_id(d.template_key);
  response->set_simulated(d.simulated);
  auto* out = response->mutable_results();
  out->Reserve(static_cast<int>(results->size()));
  for (const auto& scene : *results) {
    auto* s = out->Add();
    s->set_scene_id(scene.scene_id);
    s->mutable_scores()->Reserve(static_cast<int>(scene.scores.size()));
    for (const auto& score : scene.scores) {
      auto* a = s->add_scores();
      a->set_action(api::ActionToProto(score.action));
      a->set_expected_score(score.expected_score);
      a->set_cache_tier(static_cast<grace::v1::CacheTier>(static_cast<int>(score.tier)));
      for (size_t k = 0; k < score.letters.size(); ++k) {
        auto* t = a->add_top_k();
        t->set_token(score.letters[k].token);
        t->set_logprob(score.letters[k].logprob);
        t->set_probability(score.probability[k]);
      }
    }
  }
  return grpc::Status::OK;
}

grpc::Status LlmService::Score(grpc::ServerContext*, const grace::v1::ScoreRequest* request,
                               grace::v1::ScoreResponse* response) {
  return DoScore(*request, response);
}

grpc::Status LlmService::LabelExplanation(grpc::ServerContext*, const grace::v1::LabelExplanationRequest* request,
                                          grace::v1::LabelExplanationResponse* response) {
  auto labels = scorer_->LabelExplanation(request->text());
  if (!labels.ok()) return rpc::ToGrpc(labels.status());
  api::LabelsToProto(labels->labels, std::span<const double, core::kCategoryCount>(labels->probability),
                     response->mutable_explanation()->mutable_labels());
  response->mutable_explanation()->set_text(request->text());
  // Keyword labels (sim, replay) are not a language model's answer either.
  response->set_simulated(scorer_->simulated() || scorer_->backend().keyword_labeller());
  return grpc::Status::OK;
}

grpc::Status LlmService::GetModelInfo(grpc::ServerContext*, const grace::v1::GetModelInfoRequest*,
                                      grace::v1::ModelInfo* response) {
  const auto d = scorer_->Describe();
  api::FillModelInfo("llm", d.model_id, d.loaded_at_unix_ms, d.details, response);
  return grpc::Status::OK;
}

grpc::Status LlmService::GetCacheStats(grpc::ServerContext*, const grace::v1::GetCacheStatsRequest*,
                                       grace::v1::CacheStats* response) {
  const auto c = scorer_->CacheStats();
  response->set_l1_entries(c.l1_entries);
  response->set_l1_capacity(c.l1_capacity);
  response->set_l2_kind(c.l2_kind);
  response->set_l2_entries(c.l2_entries);
  response->set_hits_l1(c.hits_l1);
  response->set_hits_l2(c.hits_l2);
  response->set_misses(c.misses);
  response->set_coalesced(c.coalesced);
  return grpc::Status::OK;
}

}  // namespace grace::services::llm
