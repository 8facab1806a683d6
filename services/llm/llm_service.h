// The grace.v1.LlmService gRPC adapter, a callback service: reads a
// request (api::*FromProto, INVALID_ARGUMENT naming scenes[i] / actions[j]
// and the field), calls common/llm's LlmScorer, writes the response. No
// scoring logic lives here.
//
// Threads. gRPC's callback threads read every request and answer at once
// what needs no blocking work: L1 hits, and every answer of the in-memory
// backends when there is no L2 (sim, replay), keyword labels, model info.
// So cached serving costs no thread handoff. Whatever may block (L2
// lookups, backend HTTP, single-flight waits, the L2 count of
// GetCacheStats) runs on the service's WorkerPool: --worker-threads
// threads, at most --max-queued-calls calls waiting for one, beyond that
// RESOURCE_EXHAUSTED at once. One call's misses spread over idle workers,
// up to --backend-max-concurrency at once. Each call's deadline and
// cancellation (the reactor's OnCancel) go down to the cache and every HTTP
// attempt in a gRPC-free llm::CallContext.
#pragma once

#include <memory>

#include <prometheus/counter.h>
#include <prometheus/gauge.h>
#include <prometheus/registry.h>

#include "common/llm/scorer.h"
#include "common/llm/worker_pool.h"
#include "common/rpc/arena_allocator.h"
#include "common/rpc/limits.h"
#include "grace/v1/llm.grpc.pb.h"

namespace grace::services::llm {

struct LlmServiceOptions {
  int worker_threads = 16;
  int max_queued_calls = 1024;
};

class LlmService final : public grace::v1::LlmService::CallbackService {
 public:
  // The scorer must outlive the service. registry (may be null) gets
  // grace_llm_worker_calls{state} and grace_llm_worker_rejected_total.
  explicit LlmService(grace::llm::LlmScorer* scorer, LlmServiceOptions options = {},
                      std::shared_ptr<prometheus::Registry> registry = nullptr);

  grpc::ServerUnaryReactor* Score(grpc::CallbackServerContext* context, const grace::v1::ScoreRequest* request,
                                  grace::v1::ScoreResponse* response) override;
  grpc::ServerUnaryReactor* LabelExplanation(grpc::CallbackServerContext* context,
                                             const grace::v1::LabelExplanationRequest* request,
                                             grace::v1::LabelExplanationResponse* response) override;
  grpc::ServerUnaryReactor* GetModelInfo(grpc::CallbackServerContext* context,
                                         const grace::v1::GetModelInfoRequest* request,
                                         grace::v1::ModelInfo* response) override;
  grpc::ServerUnaryReactor* GetCacheStats(grpc::CallbackServerContext* context,
                                          const grace::v1::GetCacheStatsRequest* request,
                                          grace::v1::CacheStats* response) override;

  const grace::llm::WorkerPool& pool() const { return pool_; }
  // --max-batch-items for Score and --max-inflight for Score and
  // LabelExplanation.
  void SetLimits(rpc::CallLimits limits) { limits_ = limits; }

 private:
  friend class PooledCall;
  struct PoolMetrics {
    prometheus::Gauge* queued = nullptr;
    prometheus::Gauge* running = nullptr;
    prometheus::Counter* rejected = nullptr;
  };

  grace::llm::LlmScorer* scorer_;
  // Fixed for the scorer's lifetime; copied into every ScoreResponse.
  const grace::llm::ModelDescription model_;
  const LlmServiceOptions options_;
  std::shared_ptr<prometheus::Registry> registry_;
  PoolMetrics metrics_;
  rpc::CallLimits limits_;
  rpc::ArenaMessageAllocator<grace::v1::ScoreRequest, grace::v1::ScoreResponse> score_messages_;
  // Last member: destroyed (its threads joined) first.
  grace::llm::WorkerPool pool_;
};

}  // namespace grace::services::llm
