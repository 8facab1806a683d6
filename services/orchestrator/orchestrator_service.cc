#include "services/orchestrator/orchestrator_service.h"

#include <memory>
#include <vector>

#include "common/api/convert.h"
#include "common/rpc/grpc_status.h"
#include "common/rpc/transport_security.h"
#include "services/orchestrator/assess_stream.h"
#include "services/orchestrator/explain.h"
#include "services/orchestrator/stack_model_info.h"

namespace grace::services::orchestrator {
namespace {

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// A stream refused before it started (--max-inflight).
class RefusedStream final : public grpc::ServerBidiReactor<grace::v1::AssessRequest, grace::v1::AssessResponse> {
 public:
  explicit RefusedStream(const grpc::Status& status) { Finish(status); }
  void OnDone() override { delete this; }
};

std::unique_ptr<Interaction> DefaultInteraction(Backends* backends, prometheus::Registry* registry) {
  // The defaults open no store, so this cannot fail.
  auto interaction = Interaction::Create(backends, InteractionOptions{}, registry);
  return interaction.ok() ? std::move(*interaction) : nullptr;
}

}  // namespace

rpc::InflightLimiter::Token OrchestratorService::Admit(bool* refused) {
  *refused = false;
  if (inflight_ == nullptr) return nullptr;
  auto token = inflight_->TryAcquire();
  *refused = token == nullptr;
  return token;
}

OrchestratorService::OrchestratorService(std::unique_ptr<Backends> backends, AssessOptions options,
                                         prometheus::Registry* registry, std::unique_ptr<Interaction> interaction)
    : backends_(std::move(backends)),
      interaction_(interaction ? std::move(interaction) : DefaultInteraction(backends_.get(), registry)),
      assessor_(backends_.get(), options, registry, interaction_.get()),
      started_at_unix_ms_(NowUnixMs()) {
  SetMessageAllocatorFor_Assess(&assess_messages_);
  SetMessageAllocatorFor_AssessBatch(&batch_messages_);
}

grpc::ServerUnaryReactor* OrchestratorService::Assess(grpc::CallbackServerContext* context,
                                                      const grace::v1::AssessRequest* request,
                                                      grace::v1::AssessResponse* response) {
  auto* reactor = context->DefaultReactor();
  bool refused;
  auto token = Admit(&refused);
  if (refused) {
    reactor->Finish(inflight_->Refusal());
    return reactor;
  }
  auto item = std::make_shared<AssessItem>();
  item->request = request;
  item->response = response;
  assessor_.Run({item.get()}, assessor_.DeadlineFor(*context),
                [reactor, item, token] { reactor->Finish(rpc::ToGrpc(item->status)); });
  return reactor;
}

grpc::ServerUnaryReactor* OrchestratorService::AssessBatch(grpc::CallbackServerContext* context,
                                                           const grace::v1::AssessBatchRequest* request,
                                                           grace::v1::AssessBatchResponse* response) {
  auto* reactor = context->DefaultReactor();
  const int n = request->requests_size();
  if (const Status limit = rpc::CheckBatchItems(n, assessor_.options().max_batch_items, "requests"); !limit.ok()) {
    reactor->Finish(rpc::ToGrpc(limit));
    return reactor;
  }
  bool refused;
  auto token = Admit(&refused);
  if (refused) {
    reactor->Finish(inflight_->Refusal());
    return reactor;
  }
  auto items = std::make_shared<std::vector<AssessItem>>(static_cast<size_t>(n));
  response->mutable_responses()->Reserve(n);
  std::vector<AssessItem*> pointers(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    (*items)[i].request = &request->requests(i);
    (*items)[i].response = response->add_responses();
    pointers[i] = &(*items)[i];
  }
  // A failed scene is an error inside its answer; the call itself succeeds.
  assessor_.RunChunked(std::move(pointers), assessor_.DeadlineFor(*context),
                       [reactor, items, token] { reactor->Finish(grpc::Status::OK); });
  return reactor;
}

grpc::ServerBidiReactor<grace::v1::AssessRequest, grace::v1::AssessResponse>* OrchestratorService::AssessStream(
    grpc::CallbackServerContext* context) {
  bool refused;
  auto token = Admit(&refused);
  if (refused) return new RefusedStream(inflight_->Refusal());
  return new AssessStreamReactor(&assessor_, context, std::move(token));
}

grpc::ServerUnaryReactor* OrchestratorService::Explain(grpc::CallbackServerContext* context,
                                                       const grace::v1::ExplainScoresRequest* request,
                                                       grace::v1::ExplainScoresResponse* response) {
  auto* reactor = context->DefaultReactor();
  ExplainScores(*backends_, *request, assessor_.DeadlineFor(*context), response,
                [reactor](const Status& status) { reactor->Finish(rpc::ToGrpc(status)); });
  return reactor;
}

grpc::ServerUnaryReactor* OrchestratorService::GetModelInfo(grpc::CallbackServerContext* context,
                                                            const grace::v1::GetModelInfoRequest*,
                                                            grace::v1::ModelInfo* response) {
  auto* reactor = context->DefaultReactor();
  // Any known client may ask what is served; the details (backend
  // addresses, LLM endpoint, cache) are for operators (permission admin).
  const bool details = rpc::CallerOf(*context).Has(security::Permission::kAdmin);
  CollectModelInfo(*backends_, assessor_.DeadlineFor(*context), started_at_unix_ms_, response,
                   [reactor, response, details] {
                     if (!details) response->mutable_details()->clear();
                     reactor->Finish(grpc::Status::OK);
                   });
  return reactor;
}

grpc::ServerUnaryReactor* OrchestratorService::ForgetUser(grpc::CallbackServerContext* context,
                                                          const grace::v1::ForgetUserRequest* request,
                                                          grace::v1::ForgetUserResponse* response) {
  auto* reactor = context->DefaultReactor();
  auto removed = interaction_->Forget(request->user_id());
  if (removed.ok()) response->set_removed(*removed);
  reactor->Finish(rpc::ToGrpc(removed.status()));
  return reactor;
}

grpc::ServerUnaryReactor* OrchestratorService::ListMemory(grpc::CallbackServerContext* context,
                                                          const grace::v1::ListMemoryRequest* request,
                                                          grace::v1::ListMemoryResponse* response) {
  auto* reactor = context->DefaultReactor();
  auto records = interaction_->List(request->user_id());
  if (records.ok()) {
    for (const memory::MemoryRecord& r : *records) {
      auto* e = response->add_entries();
      e->set_id(r.id);
      e->set_user_id(r.user_id);
      e->set_scene_id(r.scene_id);
      for (double f : r.features) e->add_features(f);
      api::LabelsToProto(r.labels, std::nullopt, e->mutable_labels());
      e->set_created_at_unix_ms(r.created_unix_ms);
    }
  }
  reactor->Finish(rpc::ToGrpc(records.status()));
  return reactor;
}

}  // namespace grace::services::orchestrator
