// The GRACE routing of scenes through gate, llm and autoencoder, shared by
// the unary, batch and streaming forms of Assess (so they cannot disagree).
// One group of scenes goes through the stages of a GroupAssessment
// (group_assessment.h); the Assessor holds what the groups share (backends,
// options, route counters) and cuts a batch into groups.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include <grpcpp/grpcpp.h>
#include <prometheus/counter.h>
#include <prometheus/registry.h>

#include "grace/v1/orchestrator.pb.h"
#include "services/orchestrator/ask_rate.h"
#include "services/orchestrator/assess_item.h"
#include "services/orchestrator/backend_call.h"
#include "services/orchestrator/backends.h"

namespace grace::services::orchestrator {

struct AssessOptions {
  // Deadline of backend calls when the client sets none.
  std::chrono::milliseconds backend_timeout{5000};
  // Scenes per backend call in AssessBatch.
  int max_batch = 512;
  // Chunks of one AssessBatch call in flight at once.
  int batch_parallelism = 4;
  // Requests of one AssessStream in flight at once (reading pauses above),
  // and the same in bytes of requests read and not yet answered.
  int stream_window = 64;
  int64_t stream_window_bytes = int64_t{8} << 20;
  // Requests in one AssessBatch (more is INVALID_ARGUMENT).
  int max_batch_items = 10000;
  ItemLimits item_limits;
  // --ask-rate: about this share of scenes asks (ask_rate.h); negative: the
  // gate's label decides (the paper's rule).
  double ask_rate = -1;
};

class Interaction;

class Assessor {
 public:
  // backends (and interaction, when given) must outlive the assessor;
  // registry may be null. Without interaction: no questions, no memory.
  Assessor(Backends* backends, AssessOptions options, prometheus::Registry* registry,
           Interaction* interaction = nullptr);

  const AssessOptions& options() const { return options_; }
  Backends& backends() { return *backends_; }
  Interaction* interaction() { return interaction_; }
  // Never null; enabled() with --ask-rate.
  AskRate& ask_rate() { return *ask_rate_; }

  // The client's deadline, or now + backend_timeout when it set none.
  Deadline DeadlineFor(const grpc::CallbackServerContext& context) const {
    return orchestrator::DeadlineFor(context, options_.backend_timeout);
  }

  // Assesses the items as one group (one call per backend and stage) and
  // calls done once, from some thread, when every item has its answer.
  void Run(std::vector<AssessItem*> items, const CallScope& scope, std::function<void()> done);
  // The same in chunks of options().max_batch, batch_parallelism at a time.
  void RunChunked(std::vector<AssessItem*> items, const CallScope& scope, std::function<void()> done);

  // grace_route_total{route}.
  void CountRoute(grace::v1::Route route);

 private:
  Backends* backends_;
  AssessOptions options_;
  Interaction* interaction_;
  std::unique_ptr<AskRate> ask_rate_;
  std::array<prometheus::Counter*, 4> routes_{};
};

}  // namespace grace::services::orchestrator
