// grace-orchestrator: the robots' API (grace.v1.OrchestratorService). Assess
// in unary, batch and bidirectional-stream form (all through one Assessor),
// Explain (the autoencoder's c1 path, explain.h) and GetModelInfo (the
// backends' model ids, stack_model_info.h). Each handler hands its request
// to one of those and finishes with what comes back; none blocks a thread
// (backend calls are async, backend_call.h).
#pragma once

#include <memory>

#include <prometheus/registry.h>

#include "common/rpc/arena_allocator.h"
#include "common/rpc/limits.h"
#include "common/rpc/rate_limiter.h"
#include "grace/v1/orchestrator.grpc.pb.h"
#include "services/orchestrator/assessor.h"
#include "services/orchestrator/backends.h"
#include "services/orchestrator/interaction.h"

namespace grace::services::orchestrator {

class OrchestratorService final : public grace::v1::OrchestratorService::CallbackService {
 public:
  // registry may be null (no metrics). Without interaction: questions on,
  // memory off (InteractionOptions defaults).
  OrchestratorService(std::unique_ptr<Backends> backends, AssessOptions options, prometheus::Registry* registry,
                      std::unique_ptr<Interaction> interaction = nullptr);
  // Waits for every backend call's callback before the members go: a
  // callback that arrives after its client's call ended (at shutdown) still
  // uses the assessor and the interaction's memory (ThreadSanitizer saw one
  // in Interaction::Recall against ~RedisClient), and the members are
  // destroyed before backends_, which alone used to wait.
  ~OrchestratorService() override;

  grpc::ServerUnaryReactor* Assess(grpc::CallbackServerContext* context, const grace::v1::AssessRequest* request,
                                   grace::v1::AssessResponse* response) override;
  grpc::ServerUnaryReactor* AssessBatch(grpc::CallbackServerContext* context,
                                        const grace::v1::AssessBatchRequest* request,
                                        grace::v1::AssessBatchResponse* response) override;
  grpc::ServerBidiReactor<grace::v1::AssessRequest, grace::v1::AssessResponse>* AssessStream(
      grpc::CallbackServerContext* context) override;
  grpc::ServerUnaryReactor* Explain(grpc::CallbackServerContext* context,
                                    const grace::v1::ExplainScoresRequest* request,
                                    grace::v1::ExplainScoresResponse* response) override;
  grpc::ServerUnaryReactor* GetModelInfo(grpc::CallbackServerContext* context,
                                         const grace::v1::GetModelInfoRequest* request,
                                         grace::v1::ModelInfo* response) override;
  grpc::ServerUnaryReactor* ForgetUser(grpc::CallbackServerContext* context,
                                       const grace::v1::ForgetUserRequest* request,
                                       grace::v1::ForgetUserResponse* response) override;
  grpc::ServerUnaryReactor* ListMemory(grpc::CallbackServerContext* context,
                                       const grace::v1::ListMemoryRequest* request,
                                       grace::v1::ListMemoryResponse* response) override;

  // --max-inflight for Assess, AssessBatch and AssessStream (a stream is one
  // call for its whole life); null = no limit. Must outlive the service.
  void SetInflightLimiter(rpc::InflightLimiter* limiter) { inflight_ = limiter; }
  // --client-rate for the same calls, charged per scene (a stream: one per
  // stream opened); null or disabled = no per-client limit. Must outlive the
  // service.
  void SetClientRateLimiter(rpc::ClientRateLimiter* limiter) { client_rate_ = limiter; }

 private:
  // A token for one call of `scenes` scenes, or the refusal (OK status and
  // a null token when no --max-inflight is set).
  grpc::Status Admit(grpc::CallbackServerContext& context, int scenes, rpc::InflightLimiter::Token* token);

  rpc::InflightLimiter* inflight_ = nullptr;
  rpc::ClientRateLimiter* client_rate_ = nullptr;
  prometheus::Counter* rate_limited_ = nullptr;
  std::unique_ptr<Backends> backends_;
  std::unique_ptr<Interaction> interaction_;
  Assessor assessor_;
  int64_t started_at_unix_ms_;
  rpc::ArenaMessageAllocator<grace::v1::AssessRequest, grace::v1::AssessResponse> assess_messages_;
  rpc::ArenaMessageAllocator<grace::v1::AssessBatchRequest, grace::v1::AssessBatchResponse> batch_messages_;
};

}  // namespace grace::services::orchestrator
