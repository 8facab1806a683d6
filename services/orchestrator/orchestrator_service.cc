#include "services/orchestrator/orchestrator_service.h"

#include <algorithm>
#include <memory>
#include <vector>

#include "common/api/convert.h"
#include "common/rpc/grpc_status.h"
#include "common/rpc/handover_reactor.h"
#include "common/rpc/request_id.h"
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
class RefusedStream final
    : public rpc::HandOverBidiReactor<grace::v1::AssessRequest, grace::v1::AssessResponse> {
 public:
  explicit RefusedStream(const grpc::Status& status) { Finish(status); }
  void OnDone() override {
    rpc::tsan::TakeOverAtDone(this);
    delete this;
  }
};

// A unary call whose backend calls are cancelled when the client cancels
// or its deadline passes (gRPC's DefaultReactor offers no OnCancel).
// Its Finish tells TSan about gRPC's hand-over (rpc::HandOverUnaryReactor).
class CancellableUnary final : public rpc::HandOverUnaryReactor {
 public:
  CancellableUnary() : cancellation_(std::make_shared<CallCancellation>()) {}
  const std::shared_ptr<CallCancellation>& cancellation() const { return cancellation_; }
  void OnCancel() override {
    const rpc::tsan::Reaction reaction(this, rpc::tsan::Edge::kStart);
    cancellation_->Cancel();
  }
  void OnDone() override {
    rpc::tsan::TakeOverAtDone(this);
    delete this;
  }

 private:
  std::shared_ptr<CallCancellation> cancellation_;
};

// The call's x-request-id (the client's, or a new one), sent back in the
// initial metadata, with the deadline and the cancellation its backend
// calls inherit.
CallScope ScopeFor(grpc::CallbackServerContext& context, Deadline deadline,
                   std::shared_ptr<CallCancellation> cancellation) {
  std::string id = rpc::ClientRequestId(context);
  if (id.empty()) id = rpc::NewRequestId();
  context.AddInitialMetadata(rpc::kRequestIdHeader, id);
  return CallScope(deadline, std::move(id), std::move(cancellation));
}

// Whose rate a call counts against: the authenticated client id
// (--auth-tokens or an mTLS certificate name), else the peer's address
// without its port (one host's many connections are one client).
std::string ClientKey(const grpc::CallbackServerContext& context) {
  const rpc::Caller caller = rpc::CallerOf(context);
  if (!caller.client_id.empty()) return caller.client_id;
  std::string peer = context.peer();
  const bool ip = peer.starts_with("ipv4:") || peer.starts_with("ipv6:");
  if (const auto colon = peer.rfind(':'); ip && colon != std::string::npos && colon > 5 &&
                                          peer.find_first_not_of("0123456789", colon + 1) == std::string::npos) {
    peer.resize(colon);
  }
  return peer;
}

std::unique_ptr<Interaction> DefaultInteraction(Backends* backends, prometheus::Registry* registry) {
  // The defaults open no store, so this cannot fail.
  auto interaction = Interaction::Create(backends, InteractionOptions{}, registry);
  return interaction.ok() ? std::move(*interaction) : nullptr;
}

}  // namespace

grpc::Status OrchestratorService::Admit(grpc::CallbackServerContext& context, int scenes,
                                        rpc::InflightLimiter::Token* token) {
  if (inflight_ != nullptr) {
    *token = inflight_->TryAcquire();
    if (*token == nullptr) return inflight_->Refusal();
  }
  if (client_rate_ != nullptr && client_rate_->enabled()) {
    if (const Status s = client_rate_->Take(ClientKey(context), std::max(1, scenes)); !s.ok()) {
      if (rate_limited_ != nullptr) rate_limited_->Increment();
      token->reset();
      return rpc::ToGrpc(s);
    }
  }
  return grpc::Status::OK;
}

OrchestratorService::OrchestratorService(std::unique_ptr<Backends> backends, AssessOptions options,
                                         prometheus::Registry* registry, std::unique_ptr<Interaction> interaction)
    : backends_(std::move(backends)),
      interaction_(interaction ? std::move(interaction) : DefaultInteraction(backends_.get(), registry)),
      assessor_(backends_.get(), options, registry, interaction_.get()),
      started_at_unix_ms_(NowUnixMs()) {
  if (registry != nullptr) {
    // No client label: the number of clients is unbounded.
    rate_limited_ = &prometheus::BuildCounter()
                         .Name("grace_orchestrator_client_rate_limited_total")
                         .Help("Calls refused because their client was over --client-rate")
                         .Register(*registry)
                         .Add({});
  }
  SetMessageAllocatorFor_Assess(&assess_messages_);
  SetMessageAllocatorFor_AssessBatch(&batch_messages_);
}

OrchestratorService::~OrchestratorService() {
  if (backends_) backends_->Quiesce();
}

grpc::ServerUnaryReactor* OrchestratorService::Assess(grpc::CallbackServerContext* context,
                                                      const grace::v1::AssessRequest* request,
                                                      grace::v1::AssessResponse* response) {
  // Every handler takes what the thread that started the server built, and
  // hands what it did to the one that shuts it down (TSan, handover_reactor.h).
  const rpc::HandlerScope handler(this);
  auto* reactor = new CancellableUnary();
  const CallScope scope = ScopeFor(*context, assessor_.DeadlineFor(*context), reactor->cancellation());
  rpc::InflightLimiter::Token token;
  if (grpc::Status refused = Admit(*context, 1, &token); !refused.ok()) {
    reactor->Finish(grpc::Status(refused.error_code(), refused.error_message() + rpc::RequestIdSuffix(scope.request_id)));
    return rpc::HandOverReactor(reactor);
  }
  auto item = std::make_shared<AssessItem>();
  item->request = request;
  item->response = response;
  assessor_.Run({item.get()}, scope, [reactor, item, token] { reactor->Finish(rpc::ToGrpc(item->status)); });
  return rpc::HandOverReactor(reactor);
}

grpc::ServerUnaryReactor* OrchestratorService::AssessBatch(grpc::CallbackServerContext* context,
                                                           const grace::v1::AssessBatchRequest* request,
                                                           grace::v1::AssessBatchResponse* response) {
  const rpc::HandlerScope handler(this);
  auto* reactor = new CancellableUnary();
  const CallScope scope = ScopeFor(*context, assessor_.DeadlineFor(*context), reactor->cancellation());
  const int n = request->requests_size();
  if (const Status limit = rpc::CheckBatchItems(n, assessor_.options().max_batch_items, "requests"); !limit.ok()) {
    reactor->Finish(rpc::ToGrpc(limit));
    return rpc::HandOverReactor(reactor);
  }
  rpc::InflightLimiter::Token token;
  if (grpc::Status refused = Admit(*context, n, &token); !refused.ok()) {
    reactor->Finish(grpc::Status(refused.error_code(), refused.error_message() + rpc::RequestIdSuffix(scope.request_id)));
    return rpc::HandOverReactor(reactor);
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
  assessor_.RunChunked(std::move(pointers), scope, [reactor, items, token] { reactor->Finish(grpc::Status::OK); });
  return rpc::HandOverReactor(reactor);
}

grpc::ServerBidiReactor<grace::v1::AssessRequest, grace::v1::AssessResponse>* OrchestratorService::AssessStream(
    grpc::CallbackServerContext* context) {
  const rpc::HandlerScope handler(this);
  CallScope scope = ScopeFor(*context, assessor_.DeadlineFor(*context), nullptr);
  rpc::InflightLimiter::Token token;
  if (grpc::Status refused = Admit(*context, 1, &token); !refused.ok()) {
    return rpc::HandOverReactor(new RefusedStream(
        grpc::Status(refused.error_code(), refused.error_message() + rpc::RequestIdSuffix(scope.request_id))));
  }
  return rpc::HandOverReactor(
      new AssessStreamReactor(&assessor_, context, std::move(token), std::move(scope.request_id)));
}

grpc::ServerUnaryReactor* OrchestratorService::Explain(grpc::CallbackServerContext* context,
                                                       const grace::v1::ExplainScoresRequest* request,
                                                       grace::v1::ExplainScoresResponse* response) {
  const rpc::HandlerScope handler(this);
  auto* reactor = new CancellableUnary();
  CallScope scope = ScopeFor(*context, assessor_.DeadlineFor(*context), reactor->cancellation());
  ExplainScores(*backends_, *request, scope, response, [reactor, id = scope.request_id](const Status& status) {
    reactor->Finish(status.ok() ? grpc::Status::OK
                                : grpc::Status(static_cast<grpc::StatusCode>(status.code()),
                                               status.message() + rpc::RequestIdSuffix(id)));
  });
  return rpc::HandOverReactor(reactor);
}

grpc::ServerUnaryReactor* OrchestratorService::GetModelInfo(grpc::CallbackServerContext* context,
                                                            const grace::v1::GetModelInfoRequest*,
                                                            grace::v1::ModelInfo* response) {
  const rpc::HandlerScope handler(this);
  // Not the DefaultReactor: the answer is written and finished from a
  // backend callback, and gRPC frees it after OnDone, which only a reactor
  // of ours can take over (TSan, handover_reactor.h).
  auto* reactor = new CancellableUnary();
  // Any known client may ask what is served; the details (backend
  // addresses, LLM endpoint, cache) are for operators (permission admin).
  const bool details = rpc::CallerOf(*context).Has(security::Permission::kAdmin);
  CollectModelInfo(*backends_, assessor_.DeadlineFor(*context), started_at_unix_ms_, response,
                   [reactor, response, details] {
                     if (!details) response->mutable_details()->clear();
                     reactor->Finish(grpc::Status::OK);
                   });
  return rpc::HandOverReactor(reactor);
}

grpc::ServerUnaryReactor* OrchestratorService::ForgetUser(grpc::CallbackServerContext* context,
                                                          const grace::v1::ForgetUserRequest* request,
                                                          grace::v1::ForgetUserResponse* response) {
  const rpc::HandlerScope handler(this);
  auto* reactor = context->DefaultReactor();
  auto removed = interaction_->Forget(request->user_id());
  if (removed.ok()) response->set_removed(*removed);
  reactor->Finish(rpc::ToGrpc(removed.status()));
  return reactor;
}

grpc::ServerUnaryReactor* OrchestratorService::ListMemory(grpc::CallbackServerContext* context,
                                                          const grace::v1::ListMemoryRequest* request,
                                                          grace::v1::ListMemoryResponse* response) {
  const rpc::HandlerScope handler(this);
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
