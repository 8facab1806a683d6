#include "services/orchestrator/orchestrator_service.h"

#include <algorithm>
#include <map>
#include <mutex>
#include <vector>

#include "common/api/convert.h"
#include "common/rpc/channel.h"
#include "common/rpc/grpc_status.h"
#include "services/orchestrator/call.h"

namespace grace::services::orchestrator {
namespace {

using grace::v1::AssessRequest;
using grace::v1::AssessResponse;

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// One AssessStream: reads requests while at most stream_window are in flight,
// writes answers in request order. Requests are assessed in groups: while
// kGroupsInFlight groups of this stream are at the backends, newly read
// requests wait and then go together (one gate and one llm call for all of
// them), so a busy stream gets the batch form's cost per scene and an idle
// one the unary form's latency. Deleted when gRPC is done with it and no
// assessment still refers to its entries.
class StreamReactor final : public grpc::ServerBidiReactor<AssessRequest, AssessResponse> {
 public:
  StreamReactor(Assessor* assessor, grpc::CallbackServerContext* context)
      : assessor_(assessor), context_(context) {
    reading_ = std::make_unique<Entry>();
    StartRead(&reading_->request);
  }

  void OnReadDone(bool ok) override {
    if (!ok) {
      bool finish;
      {
        std::lock_guard<std::mutex> lock(mu_);
        reads_done_ = true;
        finish = ShouldFinishLocked();
      }
      if (finish) Finish(FinalStatus());
      return;
    }
    Entry* entry = reading_.get();
    uint64_t seq;
    bool read_more;
    {
      std::lock_guard<std::mutex> lock(mu_);
      seq = next_seq_++;
      entries_[seq] = std::move(reading_);
      ++inflight_;
      read_more = inflight_ < std::max(1, assessor_->options().stream_window);
      if (read_more) {
        reading_ = std::make_unique<Entry>();
      } else {
        paused_ = true;
      }
    }
    if (read_more) StartRead(&reading_->request);
    entry->item.request = &entry->request;
    entry->item.response = &entry->response;
    std::vector<Entry*> group;
    {
      std::lock_guard<std::mutex> lock(mu_);
      waiting_.push_back(entry);
      if (groups_in_flight_ < kGroupsInFlight) {
        ++groups_in_flight_;
        group.swap(waiting_);
      }
    }
    if (!group.empty()) StartGroup(std::move(group));
  }

  void OnWriteDone(bool ok) override {
    Entry* write = nullptr;
    bool resume = false;
    bool finish = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      entries_.erase(next_write_);
      ++next_write_;
      writing_ = false;
      --inflight_;
      if (!ok) broken_ = true;
      write = NextWriteLocked();
      if (paused_ && !reads_done_ && !broken_ && inflight_ < std::max(1, assessor_->options().stream_window)) {
        paused_ = false;
        resume = true;
        reading_ = std::make_unique<Entry>();
      }
      finish = ShouldFinishLocked();
    }
    if (resume) StartRead(&reading_->request);
    if (write != nullptr) StartWrite(&write->response);
    if (finish) Finish(FinalStatus());
  }

  void OnDone() override { Unref(); }

 private:
  struct Entry {
    AssessRequest request;
    AssessResponse response;
    AssessItem item;
    bool assessed = false;
  };

  static constexpr int kGroupsInFlight = 2;

  // Entries stay in entries_ (so their pointers stay valid) until written.
  void StartGroup(std::vector<Entry*> group) {
    std::vector<AssessItem*> items;
    items.reserve(group.size());
    for (Entry* e : group) items.push_back(&e->item);
    refs_.fetch_add(1, std::memory_order_relaxed);
    assessor_->Run(std::move(items), assessor_->DeadlineFor(*context_),
                   [this, group = std::move(group)] { OnAssessed(group); });
  }

  void OnAssessed(const std::vector<Entry*>& group) {
    Entry* write = nullptr;
    std::vector<Entry*> next;
    {
      std::lock_guard<std::mutex> lock(mu_);
      for (Entry* e : group) e->assessed = true;
      write = NextWriteLocked();
      if (waiting_.empty()) {
        --groups_in_flight_;
      } else {
        next.swap(waiting_);
      }
    }
    if (write != nullptr) StartWrite(&write->response);
    if (!next.empty()) StartGroup(std::move(next));
    Unref();
  }

  Entry* NextWriteLocked() {
    if (writing_ || broken_ || finished_) return nullptr;
    auto it = entries_.find(next_write_);
    if (it == entries_.end() || !it->second->assessed) return nullptr;
    writing_ = true;
    return it->second.get();
  }

  bool ShouldFinishLocked() {
    if (finished_) return false;
    if (broken_ || (reads_done_ && inflight_ == 0 && !writing_)) {
      finished_ = true;
      return true;
    }
    return false;
  }

  grpc::Status FinalStatus() const {
    return broken_ ? grpc::Status(grpc::StatusCode::CANCELLED, "stream broken while writing answers")
                   : grpc::Status::OK;
  }

  void Unref() {
    if (refs_.fetch_sub(1, std::memory_order_acq_rel) == 1) delete this;
  }

  Assessor* assessor_;
  grpc::CallbackServerContext* context_;
  std::mutex mu_;
  std::unique_ptr<Entry> reading_;
  std::map<uint64_t, std::unique_ptr<Entry>> entries_;
  uint64_t next_seq_ = 0;
  uint64_t next_write_ = 0;
  int inflight_ = 0;
  bool paused_ = false;
  std::vector<Entry*> waiting_;  // read, not yet sent to the backends
  int groups_in_flight_ = 0;
  bool reads_done_ = false;
  bool writing_ = false;
  bool broken_ = false;
  bool finished_ = false;
  // One for gRPC (released in OnDone), one per group in flight.
  std::atomic<int> refs_{1};
};

// The human scores of an Explain call in the scene's slot order.
Status ReadHumanScores(const grace::v1::ExplainScoresRequest& request, const core::Scene& scene,
                       grace::v1::ExplainInput* out) {
  const core::DatasetKind kind = core::KindOf(scene);
  const bool circle = scene.using_circle();
  const std::vector<core::Action> actions = core::SceneActions(kind, circle);
  std::vector<int> given_at(actions.size(), -1);
  for (int j = 0; j < request.human_scores_size(); ++j) {
    const std::string field = "human_scores[" + std::to_string(j) + "]";
    auto action = api::ActionFromProto(request.human_scores(j).action(), field + ".action");
    if (!action.ok()) return action.status();
    const auto slot = core::ActionSlot(kind, *action, circle);
    const std::string name = grace::v1::Action_Name(api::ActionToProto(*action));
    if (!slot) {
      return InvalidArgument(field + ".action is " + name + ", which this " + (circle ? "circle " : "arrow ") +
                             std::string(core::DatasetKindName(kind)) + " scene does not have");
    }
    if (given_at[*slot] >= 0) {
      return InvalidArgument(field + ".action " + name + " is given twice (also at human_scores[" +
                             std::to_string(given_at[*slot]) + "])");
    }
    GRACE_RETURN_IF_ERROR(core::ValidateScore(request.human_scores(j).score(), field + ".score"));
    given_at[*slot] = j;
  }
  for (size_t s = 0; s < actions.size(); ++s) {
    if (given_at[s] < 0) {
      return InvalidArgument("human_scores is missing " + grace::v1::Action_Name(api::ActionToProto(actions[s])) +
                             "; give one score for each of the scene's " + std::to_string(actions.size()) +
                             " actions");
    }
    *out->add_human_scores() = request.human_scores(given_at[s]);
  }
  return Status::Ok();
}

}  // namespace

OrchestratorService::OrchestratorService(std::unique_ptr<Backends> backends, AssessOptions options,
                                         prometheus::Registry* registry)
    : backends_(std::move(backends)), assessor_(backends_.get(), options, registry),
      started_at_unix_ms_(NowUnixMs()) {
  SetMessageAllocatorFor_Assess(&assess_messages_);
  SetMessageAllocatorFor_AssessBatch(&batch_messages_);
}

grpc::ServerUnaryReactor* OrchestratorService::Assess(grpc::CallbackServerContext* context,
                                                      const AssessRequest* request, AssessResponse* response) {
  auto* reactor = context->DefaultReactor();
  auto item = std::make_shared<AssessItem>();
  item->request = request;
  item->response = response;
  assessor_.Run({item.get()}, assessor_.DeadlineFor(*context), [reactor, item] {
    if (item->status.ok()) {
      reactor->Finish(grpc::Status::OK);
    } else {
      reactor->Finish(rpc::ToGrpc(item->status));
    }
  });
  return reactor;
}

grpc::ServerUnaryReactor* OrchestratorService::AssessBatch(grpc::CallbackServerContext* context,
                                                           const grace::v1::AssessBatchRequest* request,
                                                           grace::v1::AssessBatchResponse* response) {
  auto* reactor = context->DefaultReactor();
  const int n = request->requests_size();
  auto items = std::make_shared<std::vector<AssessItem>>(static_cast<size_t>(n));
  response->mutable_responses()->Reserve(n);
  std::vector<AssessItem*> pointers(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    (*items)[i].request = &request->requests(i);
    (*items)[i].response = response->add_responses();
    pointers[i] = &(*items)[i];
  }
  assessor_.RunChunked(std::move(pointers), assessor_.DeadlineFor(*context),
                       [reactor, items] { reactor->Finish(grpc::Status::OK); });
  return reactor;
}

grpc::ServerBidiReactor<AssessRequest, AssessResponse>* OrchestratorService::AssessStream(
    grpc::CallbackServerContext* context) {
  return new StreamReactor(&assessor_, context);
}

grpc::ServerUnaryReactor* OrchestratorService::Explain(grpc::CallbackServerContext* context,
                                                       const grace::v1::ExplainScoresRequest* request,
                                                       grace::v1::ExplainScoresResponse* response) {
  auto* reactor = context->DefaultReactor();
  if (!request->has_scene()) {
    reactor->Finish(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "scene is missing"));
    return reactor;
  }
  auto scene = api::SceneFromProto(request->scene(), "scene");
  if (!scene.ok()) {
    reactor->Finish(rpc::ToGrpc(scene.status()));
    return reactor;
  }
  auto call = std::make_shared<Call<grace::v1::ExplainRequest, grace::v1::ExplainResponse>>();
  if (Status s = ReadHumanScores(*request, *scene, call->request.add_items()); !s.ok()) {
    reactor->Finish(rpc::ToGrpc(s));
    return reactor;
  }
  call->context.set_deadline(assessor_.DeadlineFor(*context));
  Backends* backends = backends_.get();
  const auto begin = std::chrono::steady_clock::now();
  backends->autoencoder().async()->Explain(
      &call->context, &call->request, &call->response,
      [reactor, response, call, backends, begin, scene_id = scene->id](grpc::Status status) {
        backends->Observe(Backend::kAutoencoder, status.error_code(), std::chrono::steady_clock::now() - begin);
        if (!status.ok()) return reactor->Finish(rpc::ToGrpc(backends->Describe(Backend::kAutoencoder, status)));
        if (call->response.items_size() != 1) {
          return reactor->Finish(grpc::Status(grpc::StatusCode::INTERNAL, "autoencoder answered no item"));
        }
        response->set_scene_id(scene_id);
        *response->mutable_explanations() = std::move(*call->response.mutable_items(0)->mutable_explanations());
        response->set_autoencoder_model_id(call->response.model_id());
        reactor->Finish(grpc::Status::OK);
      });
  return reactor;
}

grpc::ServerUnaryReactor* OrchestratorService::GetModelInfo(grpc::CallbackServerContext* context,
                                                            const grace::v1::GetModelInfoRequest*,
                                                            grace::v1::ModelInfo* response) {
  auto* reactor = context->DefaultReactor();
  // The backends' own model info, asked concurrently; a backend that does
  // not answer shows up as <backend>_error instead of failing the call.
  struct State {
    std::mutex mu;
    int pending = kBackendCount;
    grpc::ServerUnaryReactor* reactor;
    grace::v1::ModelInfo* response;
    std::array<Call<grace::v1::GetModelInfoRequest, grace::v1::ModelInfo>, kBackendCount> calls;
  };
  auto state = std::make_shared<State>();
  state->reactor = reactor;
  state->response = response;
  response->set_service("orchestrator");
  response->set_build_version(GRACE_VERSION);
  response->set_loaded_at_unix_ms(started_at_unix_ms_);
  const Deadline deadline = std::min(assessor_.DeadlineFor(*context),
                                     std::chrono::system_clock::now() + std::chrono::seconds(2));
  Backends* backends = backends_.get();
  for (int i = 0; i < kBackendCount; ++i) {
    const Backend which = static_cast<Backend>(i);
    auto& call = state->calls[i];
    call.context.set_deadline(deadline);
    auto done = [state, backends, which, i](grpc::Status status) {
      std::lock_guard<std::mutex> lock(state->mu);
      const std::string name(BackendName(which));
      auto& details = *state->response->mutable_details();
      details[name + "_target"] = backends->target(which);
      if (status.ok()) {
        details[name + "_model_id"] = state->calls[i].response.model_id();
        details[name + "_build_version"] = state->calls[i].response.build_version();
      } else {
        details[name + "_error"] = backends->Describe(which, status).message();
      }
      if (--state->pending > 0) return;
      auto id = [&](const std::string& n) {
        auto it = details.find(n + "_model_id");
        return it == details.end() ? std::string("?") : it->second;
      };
      state->response->set_model_id("gate=" + id("gate") + ";llm=" + id("llm") + ";autoencoder=" + id("autoencoder"));
      state->reactor->Finish(grpc::Status::OK);
    };
    switch (which) {
      case Backend::kGate:
        backends->gate().async()->GetModelInfo(&call.context, &call.request, &call.response, done);
        break;
      case Backend::kLlm:
        backends->llm().async()->GetModelInfo(&call.context, &call.request, &call.response, done);
        break;
      case Backend::kAutoencoder:
        backends->autoencoder().async()->GetModelInfo(&call.context, &call.request, &call.response, done);
        break;
    }
  }
  return reactor;
}

}  // namespace grace::services::orchestrator
