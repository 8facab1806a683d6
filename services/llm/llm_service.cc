#include "services/llm/llm_service.h"

#include <atomic>
#include <chrono>
#include <functional>

#include "common/api/convert.h"
#include "common/api/model_info.h"
#include "common/rpc/grpc_status.h"
#include "common/rpc/handover_reactor.h"
#include "common/rpc/request_id.h"

namespace grace::services::llm {

using grace::llm::CallContext;

namespace {

// A ScoreRequest read into the library's types. The scenes' storage is
// what a ScoreCall points at: moving the vectors keeps it in place.
struct ScoreQuery {
  std::vector<core::Scene> scenes;
  std::vector<core::Action> actions;
};

StatusOr<ScoreQuery> ReadScoreRequest(const grace::v1::ScoreRequest& request) {
  ScoreQuery q;
  q.actions.reserve(request.actions_size());
  for (int j = 0; j < request.actions_size(); ++j) {
    GRACE_ASSIGN_OR_RETURN(core::Action action,
                           api::ActionFromProto(request.actions(j), "actions[" + std::to_string(j) + "]"));
    q.actions.push_back(action);
  }
  q.scenes.reserve(request.scenes_size());
  for (int i = 0; i < request.scenes_size(); ++i) {
    GRACE_ASSIGN_OR_RETURN(core::Scene scene,
                           api::SceneFromProto(request.scenes(i), "scenes[" + std::to_string(i) + "]"));
    q.scenes.push_back(std::move(scene));
  }
  return q;
}

void WriteScoreResponse(const grace::llm::ModelDescription& model, const std::vector<grace::llm::SceneScores>& results,
                        grace::v1::ScoreResponse* response) {
  response->set_backend(model.backend);
  response->set_model_id(model.model_id);
  response->set_template_id(model.template_key);
  response->set_simulated(model.simulated);
  auto* out = response->mutable_results();
  out->Reserve(static_cast<int>(results.size()));
  for (const auto& scene : results) {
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
}

void WriteLabels(const grace::llm::LabelResult& labels, std::string_view text, bool simulated,
                 grace::v1::LabelExplanationResponse* response) {
  api::LabelsToProto(labels.labels, std::span<const double, core::kCategoryCount>(labels.probability),
                     response->mutable_explanation()->mutable_labels());
  response->mutable_explanation()->set_text(std::string(text));
  response->set_simulated(simulated);
}

grpc::ServerUnaryReactor* FinishNow(grpc::CallbackServerContext* context, const grpc::Status& status) {
  auto* reactor = context->DefaultReactor();
  reactor->Finish(status);
  return reactor;
}

// The gRPC deadline on the steady clock; none when the caller set none.
CallContext::Clock::time_point SteadyDeadline(std::chrono::system_clock::time_point deadline) {
  const auto left = deadline - std::chrono::system_clock::now();
  // gRPC reports "no deadline" as a time point centuries away.
  if (left > std::chrono::hours(24 * 365)) return CallContext::Clock::time_point::max();
  return CallContext::Clock::now() + std::chrono::duration_cast<CallContext::Clock::duration>(left);
}

}  // namespace

// A call whose work may block: Run() goes to the service's pool and the
// call finishes with its status from there. OnCancel (the client went away,
// or the deadline passed) sets the flag Run's CallContext carries. Its
// Finish tells TSan about gRPC's hand-over (rpc::HandOverUnaryReactor).
class PooledCall : public rpc::HandOverUnaryReactor {
 public:
  PooledCall(LlmService* service, grpc::CallbackServerContext* context)
      : service_(service),
        cancelled_(std::make_shared<std::atomic<bool>>(false)),
        call_(SteadyDeadline(context->deadline()), cancelled_),
        request_id_(rpc::ClientRequestId(*context)) {}

  // Queues the work, or refuses the call when the queue is full.
  void Start() {
    auto& m = service_->metrics_;
    if (m.queued) m.queued->Increment();
    if (service_->pool_.TrySubmit([this] { RunAndFinish(); })) return;
    if (m.queued) m.queued->Decrement();
    if (m.rejected) m.rejected->Increment();
    const auto& o = service_->options_;
    Finish(grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                        "grace-llm is busy: " + std::to_string(o.max_queued_calls) + " calls already wait for its " +
                            std::to_string(o.worker_threads) +
                            " worker threads (--max-queued-calls, --worker-threads); retry later"));
  }

  void OnCancel() override {
    const rpc::tsan::Reaction reaction(this, rpc::tsan::Edge::kStart);
    cancelled_->store(true);
  }
  void OnDone() override {
    rpc::tsan::TakeOverAtDone(this);
    delete this;
  }
  // The call's --max-inflight slot, released with the call.
  void Hold(rpc::InflightLimiter::Token token) { token_ = std::move(token); }

 protected:
  virtual Status Run(const CallContext& call) = 0;
  grace::llm::LlmScorer& scorer() { return *service_->scorer_; }
  grace::llm::WorkerPool& pool() { return service_->pool_; }
  const grace::llm::ModelDescription& model() const { return service_->model_; }

 private:
  void RunAndFinish() {
    auto& m = service_->metrics_;
    if (m.queued) m.queued->Decrement();
    if (m.running) m.running->Increment();
    // The HTTP and cache log lines of this call carry its x-request-id.
    const rpc::ScopedRequestId mark(request_id_);
    // A call that waited past its deadline, or was cancelled while queued,
    // costs no backend work.
    Status waited = call_.Check("while it waited for a worker thread");
    const grpc::Status status = rpc::ToGrpc(waited.ok() ? Run(call_) : waited);
    if (m.running) m.running->Decrement();
    Finish(status);  // OnDone may delete this at once: nothing after it
  }

  LlmService* service_;
  std::shared_ptr<std::atomic<bool>> cancelled_;
  const CallContext call_;
  const std::string request_id_;
  rpc::InflightLimiter::Token token_;
};

namespace {

// The misses of one Score call; owns what its ScoreCall points at.
class PooledScore final : public PooledCall {
 public:
  PooledScore(LlmService* service, grpc::CallbackServerContext* context, ScoreQuery query,
              grace::llm::ScoreCall score, grace::v1::ScoreResponse* response)
      : PooledCall(service, context), query_(std::move(query)), score_(std::move(score)), response_(response) {}

 private:
  Status Run(const CallContext& call) override {
    GRACE_RETURN_IF_ERROR(scorer().FinishScore(score_, call, &pool()));
    WriteScoreResponse(model(), score_.results(), response_);
    return Status::Ok();
  }

  ScoreQuery query_;
  grace::llm::ScoreCall score_;
  grace::v1::ScoreResponse* response_;
};

// Any other call's blocking work, as a function.
class PooledFunction final : public PooledCall {
 public:
  PooledFunction(LlmService* service, grpc::CallbackServerContext* context,
                 std::function<Status(const CallContext&)> work)
      : PooledCall(service, context), work_(std::move(work)) {}

 private:
  Status Run(const CallContext& call) override { return work_(call); }

  std::function<Status(const CallContext&)> work_;
};

}  // namespace

LlmService::LlmService(grace::llm::LlmScorer* scorer, LlmServiceOptions options,
                       std::shared_ptr<prometheus::Registry> registry)
    : scorer_(scorer),
      model_(scorer->Describe()),
      options_(options),
      registry_(std::move(registry)),
      pool_(options.worker_threads, static_cast<size_t>(std::max(0, options.max_queued_calls))) {
  SetMessageAllocatorFor_Score(&score_messages_);
  if (registry_) {
    auto& calls = prometheus::BuildGauge()
                      .Name("grace_llm_worker_calls")
                      .Help("Calls on grace-llm's worker pool, waiting for a thread (queued) or running")
                      .Register(*registry_);
    metrics_.queued = &calls.Add({{"state", "queued"}});
    metrics_.running = &calls.Add({{"state", "running"}});
    metrics_.rejected = &prometheus::BuildCounter()
                             .Name("grace_llm_worker_rejected_total")
                             .Help("Calls refused with RESOURCE_EXHAUSTED because --max-queued-calls wait already")
                             .Register(*registry_)
                             .Add({});
  }
}

grpc::ServerUnaryReactor* LlmService::Score(grpc::CallbackServerContext* context,
                                            const grace::v1::ScoreRequest* request,
                                            grace::v1::ScoreResponse* response) {
  // Every handler takes what the thread that started the server built, and
  // hands what it did to the one that shuts it down (TSan, handover_reactor.h).
  const rpc::HandlerScope handler(this);
  rpc::InflightLimiter::Token token;
  if (grpc::Status admit = limits_.Admit(request->scenes_size(), "scenes", &token); !admit.ok()) {
    return FinishNow(context, admit);
  }
  auto query = ReadScoreRequest(*request);
  if (!query.ok()) return FinishNow(context, rpc::ToGrpc(query.status()));
  auto score = scorer_->StartScore(query->scenes, query->actions, {.top_k = !request->omit_top_k()});
  if (!score.ok()) return FinishNow(context, rpc::ToGrpc(score.status()));
  if (score->complete()) {
    WriteScoreResponse(model_, score->results(), response);
    return FinishNow(context, grpc::Status::OK);
  }
  auto* call = new PooledScore(this, context, std::move(*query), std::move(*score), response);
  call->Hold(std::move(token));
  call->Start();
  return rpc::HandOverReactor(call);
}

grpc::ServerUnaryReactor* LlmService::LabelExplanation(grpc::CallbackServerContext* context,
                                                       const grace::v1::LabelExplanationRequest* request,
                                                       grace::v1::LabelExplanationResponse* response) {
  const rpc::HandlerScope handler(this);
  // Keyword labels (sim, replay) are not a language model's answer either.
  const bool simulated = scorer_->simulated() || scorer_->labels_locally();
  auto label = [this, request, response, simulated](const CallContext& call, grace::llm::WorkerPool* pool) -> Status {
    GRACE_ASSIGN_OR_RETURN(auto labels, scorer_->LabelExplanation(request->text(), call, pool));
    WriteLabels(labels, request->text(), simulated, response);
    return Status::Ok();
  };
  rpc::InflightLimiter::Token token;
  if (grpc::Status admit = limits_.Admit(1, "text", &token); !admit.ok()) return FinishNow(context, admit);
  if (scorer_->labels_locally()) return FinishNow(context, rpc::ToGrpc(label(CallContext(), nullptr)));
  auto* call = new PooledFunction(this, context, [this, label](const CallContext& c) { return label(c, &pool_); });
  call->Hold(std::move(token));
  call->Start();
  return rpc::HandOverReactor(call);
}

grpc::ServerUnaryReactor* LlmService::GetModelInfo(grpc::CallbackServerContext* context,
                                                   const grace::v1::GetModelInfoRequest*,
                                                   grace::v1::ModelInfo* response) {
  const rpc::HandlerScope handler(this);
  const auto d = scorer_->Describe();
  api::FillModelInfo("llm", d.model_id, d.loaded_at_unix_ms, d.details, response);
  return FinishNow(context, grpc::Status::OK);
}

grpc::ServerUnaryReactor* LlmService::GetCacheStats(grpc::CallbackServerContext* context,
                                                    const grace::v1::GetCacheStatsRequest*,
                                                    grace::v1::CacheStats* response) {
  const rpc::HandlerScope handler(this);
  // Counting L2's entries is a query to SQLite or Redis: on the pool.
  auto* call = new PooledFunction(this, context, [this, response](const CallContext&) {
    const auto c = scorer_->CacheStats();
    response->set_l1_entries(c.l1_entries);
    response->set_l1_capacity(c.l1_capacity);
    response->set_l2_kind(c.l2_kind);
    response->set_l2_entries(c.l2_entries);
    response->set_hits_l1(c.hits_l1);
    response->set_hits_l2(c.hits_l2);
    response->set_misses(c.misses);
    response->set_coalesced(c.coalesced);
    return Status::Ok();
  });
  call->Start();
  return rpc::HandOverReactor(call);
}

}  // namespace grace::services::llm
