#include "services/orchestrator/assessor.h"

#include <atomic>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>

#include "common/api/convert.h"
#include "services/orchestrator/call.h"

namespace grace::services::orchestrator {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string ActionName(core::Action a) { return grace::v1::Action_Name(api::ActionToProto(a)); }

// Starts an async call; done(call) runs on a gRPC thread when it completes.
template <typename Req, typename Resp, typename Start, typename Done>
void Invoke(Backends* backends, Backend which, Deadline deadline, std::shared_ptr<Call<Req, Resp>> call, Start start,
            Done done) {
  call->context.set_deadline(deadline);
  const auto begin = Clock::now();
  Call<Req, Resp>* raw = call.get();
  start(&raw->context, &raw->request, &raw->response,
        [backends, which, begin, call = std::move(call), done = std::move(done)](grpc::Status status) mutable {
          backends->Observe(which, status.error_code(), Clock::now() - begin);
          call->status = std::move(status);
          done(*call);
          // The context goes before `done` (which holds the job and its
          // Backends::InFlight token), so ~Backends never races it.
          call.reset();
        });
}

void AddScores(const std::vector<core::Action>& actions, const std::array<double, core::kActionCount + 1>& by_action,
               google::protobuf::RepeatedPtrField<grace::v1::ActionScore>* out) {
  out->Reserve(static_cast<int>(actions.size()));
  for (core::Action a : actions) {
    auto* s = out->Add();
    s->set_action(api::ActionToProto(a));
    s->set_score(by_action[static_cast<int>(a)]);
  }
}

bool SameActions(const grace::v1::AssessRequest& a, const grace::v1::AssessRequest& b) {
  if (a.actions_size() != b.actions_size()) return false;
  for (int i = 0; i < a.actions_size(); ++i) {
    if (a.actions(i) != b.actions(i)) return false;
  }
  return true;
}

// One group of items going through the stages; owned by the callbacks in
// flight (shared_ptr), finished exactly once.
class Job : public std::enable_shared_from_this<Job> {
 public:
  Job(Assessor* assessor, std::vector<AssessItem*> items, Deadline deadline, std::function<void()> done)
      : in_flight_(&assessor->backends()), a_(assessor), b_(&assessor->backends()), items_(std::move(items)),
        deadline_(deadline),
        done_(std::move(done)) {}

  void Start() {
    for (AssessItem* item : items_) {
      item->Reset();
      item->status = PrepareItem(item);
      if (item->status.ok()) live_.push_back(item);
    }
    if (live_.empty()) return Finish();
    auto self = shared_from_this();
    pending_.store(2);

    auto gate = std::make_shared<Call<grace::v1::ClassifyRequest, grace::v1::ClassifyResponse>>();
    auto llm = std::make_shared<Call<grace::v1::ScoreRequest, grace::v1::ScoreResponse>>();
    gate->request.mutable_scenes()->Reserve(static_cast<int>(live_.size()));
    llm->request.mutable_scenes()->Reserve(static_cast<int>(live_.size()));
    llm->request.set_omit_top_k(true);  // the routes need expected scores only
    bool same_actions = true;
    for (AssessItem* item : live_) {
      api::SceneToProto(item->scene, gate->request.add_scenes());
      *llm->request.add_scenes() = gate->request.scenes(gate->request.scenes_size() - 1);
      same_actions = same_actions && SameActions(*item->request, *live_.front()->request);
    }
    // One actions list serves the whole group; mixed lists ask for every
    // action and keep the ones each item wants.
    if (same_actions) *llm->request.mutable_actions() = live_.front()->request->actions();
    gate_ = gate;
    llm_ = llm;
    Invoke(b_, Backend::kGate, deadline_, gate,
           [this](auto* c, auto* q, auto* r, auto cb) { b_->gate().async()->Classify(c, q, r, std::move(cb)); },
           [self](auto&) { self->JoinFirstStage(); });
    Invoke(b_, Backend::kLlm, deadline_, llm,
           [this](auto* c, auto* q, auto* r, auto cb) { b_->llm().async()->Score(c, q, r, std::move(cb)); },
           [self](auto&) { self->JoinFirstStage(); });
  }

 private:
  void JoinFirstStage() {
    if (pending_.fetch_sub(1, std::memory_order_acq_rel) != 1) return;
    const grpc::Status& gs = gate_->status;
    const grpc::Status& ls = llm_->status;
    if (!gs.ok() || !ls.ok()) {
      const Backend which = !gs.ok() ? Backend::kGate : Backend::kLlm;
      const grpc::Status& s = !gs.ok() ? gs : ls;
      if (s.error_code() == grpc::StatusCode::INVALID_ARGUMENT && live_.size() > 1) return SplitFirstStage();
      const Status failure = b_->Describe(which, s);
      for (AssessItem* item : live_) item->status = failure;
      return Finish();
    }
    const auto& gate = gate_->response;
    const auto& llm = llm_->response;
    const int n = static_cast<int>(live_.size());
    if (gate.results_size() != n || llm.results_size() != n) {
      const Status failure = Internal("backends answered " + std::to_string(gate.results_size()) + " (gate) and " +
                                      std::to_string(llm.results_size()) + " (llm) results for " +
                                      std::to_string(n) + " scenes");
      for (AssessItem* item : live_) item->status = failure;
      return Finish();
    }
    for (int i = 0; i < n; ++i) {
      AssessItem* item = live_[i];
      for (const auto& s : llm.results(i).scores()) {
        const int a = s.action();
        if (a > 0 && a <= core::kActionCount) item->llm_by_action[a] = s.expected_score();
      }
      bool complete = true;
      for (core::Action a : item->actions) {
        if (std::isnan(item->llm_by_action[static_cast<int>(a)])) {
          item->status = Internal("llm answered scene " + item->scene.id + " without " + ActionName(a));
          complete = false;
          break;
        }
      }
      if (!complete) continue;
      auto* r = item->response;
      r->set_scene_id(item->scene.id);
      r->set_p_uncertain(gate.results(i).p_uncertain());
      r->set_gate_model_id(gate.model_id());
      r->set_llm_model_id(llm.model_id());
      AddScores(item->actions, item->llm_by_action, r->mutable_llm_scores());
      if (gate.results(i).label() != grace::v1::CERTAINTY_UNCERTAIN) {
        r->set_route(grace::v1::ROUTE_CERTAIN);
        *r->mutable_final_scores() = r->llm_scores();
      } else if (!item->has_explanation()) {
        r->set_route(grace::v1::ROUTE_UNCERTAIN_NEEDS_EXPLANATION);
        *r->mutable_final_scores() = r->llm_scores();
        r->set_provisional(true);
        r->set_explanation_request(ExplanationRequestText(item->scene));
      } else {
        correct_.push_back(item);
      }
    }
    gate_.reset();
    llm_.reset();
    if (correct_.empty()) return Finish();
    PrepareCorrection();
  }

  // Some scene of the group was refused: ask again one scene at a time, so
  // only that scene fails.
  void SplitFirstStage() {
    auto self = shared_from_this();
    auto remaining = std::make_shared<std::atomic<int>>(static_cast<int>(live_.size()));
    for (AssessItem* item : live_) {
      auto sub = std::make_shared<Job>(a_, std::vector<AssessItem*>{item}, deadline_, [self, remaining] {
        if (remaining->fetch_sub(1, std::memory_order_acq_rel) == 1) self->FinishWithoutRecount();
      });
      sub->Start();
    }
  }

  // Stage 2: labels for free text, full LLM score vectors for items that
  // asked for a subset of actions (the autoencoder needs all of them).
  void PrepareCorrection() {
    auto self = shared_from_this();
    std::map<std::string, std::vector<AssessItem*>> texts;
    std::vector<AssessItem*> need_scores;
    for (AssessItem* item : correct_) {
      if (item->has_text()) texts[item->request->explanation().text()].push_back(item);
      for (core::Action a : item->scene_actions) {
        if (std::isnan(item->llm_by_action[static_cast<int>(a)])) {
          need_scores.push_back(item);
          break;
        }
      }
    }
    const int calls = static_cast<int>(texts.size()) + (need_scores.empty() ? 0 : 1);
    if (calls == 0) return RunCorrect();
    pending_.store(calls);
    for (auto& [text, group] : texts) {
      auto call = std::make_shared<Call<grace::v1::LabelExplanationRequest, grace::v1::LabelExplanationResponse>>();
      call->request.set_text(text);
      Invoke(b_, Backend::kLlm, deadline_, call,
             [this](auto* c, auto* q, auto* r, auto cb) {
               b_->llm().async()->LabelExplanation(c, q, r, std::move(cb));
             },
             [self, group = std::move(group)](auto& done) {
               self->ApplyLabels(done.status, done.response, group);
               self->JoinSecondStage();
             });
    }
    if (!need_scores.empty()) {
      auto call = std::make_shared<Call<grace::v1::ScoreRequest, grace::v1::ScoreResponse>>();
      for (AssessItem* item : need_scores) api::SceneToProto(item->scene, call->request.add_scenes());
      call->request.set_omit_top_k(true);
      Invoke(b_, Backend::kLlm, deadline_, call,
             [this](auto* c, auto* q, auto* r, auto cb) { b_->llm().async()->Score(c, q, r, std::move(cb)); },
             [self, need_scores](auto& done) {
               self->ApplyFullScores(done.status, done.response, need_scores);
               self->JoinSecondStage();
             });
    }
  }

  void ApplyLabels(const grpc::Status& status, const grace::v1::LabelExplanationResponse& response,
                   const std::vector<AssessItem*>& group) {
    Status failure = status.ok() ? Status::Ok() : b_->Describe(Backend::kLlm, status);
    core::Labels labels{};
    std::array<double, core::kCategoryCount> probability{};
    if (failure.ok()) {
      auto parsed = api::LabelsFromProto(response.explanation().labels(), "LabelExplanation.explanation.labels");
      if (!parsed.ok()) {
        failure = Internal("llm labelled the explanation text badly: " + parsed.status().message());
      } else {
        labels = *parsed;
        for (int c = 0; c < core::kCategoryCount; ++c) probability[c] = std::max(labels[c], 1.0 - labels[c]);
        for (const auto& l : response.explanation().labels()) {
          const int c = l.category() - 1;
          if (c >= 0 && c < core::kCategoryCount && l.probability() > 0) probability[c] = l.probability();
        }
      }
    }
    for (AssessItem* item : group) {
      if (!failure.ok()) {
        item->status = failure;
        continue;
      }
      item->labels = labels;
      item->label_probability = probability;
      item->labels_from_text = true;
    }
  }

  void ApplyFullScores(const grpc::Status& status, const grace::v1::ScoreResponse& response,
                       const std::vector<AssessItem*>& group) {
    Status failure = status.ok() ? Status::Ok() : b_->Describe(Backend::kLlm, status);
    if (failure.ok() && response.results_size() != static_cast<int>(group.size())) {
      failure = Internal("llm answered " + std::to_string(response.results_size()) + " results for " +
                         std::to_string(group.size()) + " scenes");
    }
    for (size_t i = 0; i < group.size(); ++i) {
      if (!failure.ok()) {
        group[i]->status = failure;
        continue;
      }
      for (const auto& s : response.results(static_cast<int>(i)).scores()) {
        const int a = s.action();
        if (a > 0 && a <= core::kActionCount) group[i]->llm_by_action[a] = s.expected_score();
      }
    }
  }

  void JoinSecondStage() {
    if (pending_.fetch_sub(1, std::memory_order_acq_rel) != 1) return;
    RunCorrect();
  }

  // Stage 3: one Correct call for the group (scene by scene if refused).
  void RunCorrect() {
    std::vector<AssessItem*> ready;
    for (AssessItem* item : correct_) {
      if (item->status.ok()) ready.push_back(item);
    }
    if (ready.empty()) return Finish();
    correct_pending_.store(1);
    Correct(std::move(ready), /*may_split=*/true);
  }

  void Correct(std::vector<AssessItem*> group, bool may_split) {
    auto self = shared_from_this();
    auto call = std::make_shared<Call<grace::v1::CorrectRequest, grace::v1::CorrectResponse>>();
    call->request.mutable_items()->Reserve(static_cast<int>(group.size()));
    for (AssessItem* item : group) {
      auto* in = call->request.add_items();
      for (core::Action a : item->scene_actions) {
        const double s = item->llm_by_action[static_cast<int>(a)];
        if (std::isnan(s)) {
          item->status = Internal("llm gave no score for " + ActionName(a) + " of scene " + item->scene.id);
          continue;
        }
        auto* score = in->add_llm_scores();
        score->set_action(api::ActionToProto(a));
        score->set_score(s);
      }
      api::LabelsToProto(item->labels, std::nullopt, in->mutable_explanation()->mutable_labels());
    }
    Invoke(b_, Backend::kAutoencoder, deadline_, call,
           [this](auto* c, auto* q, auto* r, auto cb) { b_->autoencoder().async()->Correct(c, q, r, std::move(cb)); },
           [self, group = std::move(group), may_split](auto& done) {
             self->ApplyCorrection(done.status, done.response, group, may_split);
           });
  }

  void ApplyCorrection(const grpc::Status& status, const grace::v1::CorrectResponse& response,
                       const std::vector<AssessItem*>& group, bool may_split) {
    // FAILED_PRECONDITION: some scene does not fit the loaded autoencoder
    // (8 vs 9 actions); asked one by one, only those scenes fail.
    const bool per_scene = status.error_code() == grpc::StatusCode::INVALID_ARGUMENT ||
                           status.error_code() == grpc::StatusCode::FAILED_PRECONDITION;
    if (per_scene && may_split && group.size() > 1) {
      correct_pending_.fetch_add(static_cast<int>(group.size()), std::memory_order_acq_rel);
      for (AssessItem* item : group) Correct({item}, false);
      return JoinCorrect();
    }
    Status failure = status.ok() ? Status::Ok() : b_->Describe(Backend::kAutoencoder, status);
    if (failure.ok() && response.items_size() != static_cast<int>(group.size())) {
      failure = Internal("autoencoder answered " + std::to_string(response.items_size()) + " items for " +
                         std::to_string(group.size()));
    }
    for (size_t i = 0; i < group.size(); ++i) {
      AssessItem* item = group[i];
      if (!item->status.ok()) continue;
      if (!failure.ok()) {
        item->status = failure;
        continue;
      }
      const auto& out = response.items(static_cast<int>(i));
      std::array<double, core::kActionCount + 1> corrected;
      corrected.fill(kNaN);
      for (const auto& s : out.corrected_scores()) {
        const int a = s.action();
        if (a > 0 && a <= core::kActionCount) corrected[a] = s.score();
      }
      auto* r = item->response;
      r->set_route(grace::v1::ROUTE_UNCERTAIN_CORRECTED);
      AddScores(item->actions, corrected, r->mutable_corrected_scores());
      *r->mutable_final_scores() = r->corrected_scores();
      r->set_autoencoder_model_id(response.model_id());
      if (item->labels_from_text) {
        api::LabelsToProto(item->labels, item->label_probability, r->mutable_explanation_used());
      } else {
        api::LabelsToProto(item->labels, std::nullopt, r->mutable_explanation_used());
      }
      for (const auto& s : r->corrected_scores()) {
        if (std::isnan(s.score())) {
          item->status = Internal("autoencoder gave no corrected score for " +
                                  grace::v1::Action_Name(s.action()) + " of scene " + item->scene.id);
          break;
        }
      }
    }
    JoinCorrect();
  }

  void JoinCorrect() {
    if (correct_pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) Finish();
  }

  void Finish() {
    for (AssessItem* item : items_) {
      if (item->status.ok()) {
        a_->CountRoute(item->response->route());
      } else {
        item->response->Clear();
        item->response->set_scene_id(item->request->scene().scene_id());
        item->response->mutable_error()->set_code(static_cast<int>(item->status.code()));
        item->response->mutable_error()->set_message(item->status.message());
      }
    }
    FinishWithoutRecount();
  }

  // After a split the sub-jobs have finished (and counted) every item.
  void FinishWithoutRecount() {
    auto done = std::move(done_);
    done();
  }

  // First member, so it is destroyed last, after the calls below.
  Backends::InFlight in_flight_;
  Assessor* a_;
  Backends* b_;
  std::vector<AssessItem*> items_;
  Deadline deadline_;
  std::function<void()> done_;
  std::vector<AssessItem*> live_;
  std::vector<AssessItem*> correct_;
  std::atomic<int> pending_{0};
  std::atomic<int> correct_pending_{0};
  std::shared_ptr<Call<grace::v1::ClassifyRequest, grace::v1::ClassifyResponse>> gate_;
  std::shared_ptr<Call<grace::v1::ScoreRequest, grace::v1::ScoreResponse>> llm_;
};

// Runs the chunks of one batch, at most `parallelism` at a time.
class ChunkedRun : public std::enable_shared_from_this<ChunkedRun> {
 public:
  ChunkedRun(Assessor* a, std::vector<AssessItem*> items, Deadline deadline, std::function<void()> done)
      : a_(a), items_(std::move(items)), deadline_(deadline), done_(std::move(done)) {
    const size_t size = static_cast<size_t>(std::max(1, a_->options().max_batch));
    chunks_ = (items_.size() + size - 1) / size;
    remaining_.store(static_cast<int>(chunks_));
  }

  void Start() {
    if (chunks_ == 0) return done_();
    const size_t parallel = std::min(chunks_, static_cast<size_t>(std::max(1, a_->options().batch_parallelism)));
    for (size_t i = 0; i < parallel; ++i) Next();
  }

 private:
  void Next() {
    const size_t chunk = next_.fetch_add(1);
    if (chunk >= chunks_) return;
    const size_t size = static_cast<size_t>(std::max(1, a_->options().max_batch));
    const size_t begin = chunk * size;
    const size_t end = std::min(items_.size(), begin + size);
    std::vector<AssessItem*> part(items_.begin() + static_cast<std::ptrdiff_t>(begin),
                                  items_.begin() + static_cast<std::ptrdiff_t>(end));
    auto self = shared_from_this();
    auto job = std::make_shared<Job>(a_, std::move(part), deadline_, [self] {
      if (self->remaining_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
        auto done = std::move(self->done_);
        done();
      } else {
        self->Next();
      }
    });
    job->Start();
  }

  Assessor* a_;
  std::vector<AssessItem*> items_;
  Deadline deadline_;
  std::function<void()> done_;
  size_t chunks_ = 0;
  std::atomic<size_t> next_{0};
  std::atomic<int> remaining_{0};
};

}  // namespace

void AssessItem::Reset() {
  status = Status::Ok();
  response->Clear();
  scene_actions.clear();
  actions.clear();
  has_labels = false;
  labels_from_text = false;
  llm_by_action.fill(kNaN);
}

Status PrepareItem(AssessItem* item) {
  const grace::v1::AssessRequest& req = *item->request;
  if (!req.has_scene()) return InvalidArgument("scene is missing");
  auto scene = api::SceneFromProto(req.scene(), "scene");
  if (!scene.ok()) return scene.status();
  item->scene = std::move(*scene);
  const core::DatasetKind kind = core::KindOf(item->scene);
  const bool circle = item->scene.using_circle();
  item->scene_actions = core::SceneActions(kind, circle);
  if (req.actions_size() == 0) {
    item->actions = item->scene_actions;
  } else {
    std::array<bool, core::kActionCount + 1> seen{};
    for (int i = 0; i < req.actions_size(); ++i) {
      const std::string field = "actions[" + std::to_string(i) + "]";
      auto action = api::ActionFromProto(req.actions(i), field);
      if (!action.ok()) return action.status();
      if (!core::ActionSlot(kind, *action, circle)) {
        return InvalidArgument(field + " is " + ActionName(*action) + ", which this " +
                               (circle ? "circle " : "arrow ") + std::string(core::DatasetKindName(kind)) +
                               " scene does not have");
      }
      if (seen[static_cast<int>(*action)]) return InvalidArgument(field + " " + ActionName(*action) + " is given twice");
      seen[static_cast<int>(*action)] = true;
      item->actions.push_back(*action);
    }
  }
  if (req.has_explanation() && req.explanation().labels_size() > 0) {
    auto labels = api::LabelsFromProto(req.explanation().labels(), "explanation.labels");
    if (!labels.ok()) return labels.status();
    item->labels = *labels;
    item->has_labels = true;
  }
  return Status::Ok();
}

std::string ExplanationRequestText(const core::Scene& scene) {
  // One question per explanation category (core::Categories() order), so an
  // answer maps onto the labels the autoencoder takes.
  std::string text = "People would likely disagree about how appropriate the robot's actions are in this scene";
  if (!scene.id.empty()) text += " (" + scene.id + ")";
  text +=
      ". Please say why you would score them as you do: are the people busy or available, is it dangerous or "
      "safe, is the robot facing the people or not, is the working area small or big, is the robot capable of "
      "the task, is it too close or far enough, is the room crowded or empty? Then send the scene again with "
      "your answer as the explanation (labels or free text).";
  return text;
}

Assessor::Assessor(Backends* backends, AssessOptions options, prometheus::Registry* registry)
    : backends_(backends), options_(options) {
  if (registry != nullptr) {
    auto& family = prometheus::BuildCounter()
                       .Name("grace_route_total")
                       .Help("Assessed scenes by route")
                       .Register(*registry);
    for (int r = 1; r <= 3; ++r) {
      routes_[r] = &family.Add({{"route", grace::v1::Route_Name(static_cast<grace::v1::Route>(r))}});
    }
  }
}

void Assessor::CountRoute(grace::v1::Route route) {
  const int r = static_cast<int>(route);
  if (r > 0 && r < static_cast<int>(routes_.size()) && routes_[r] != nullptr) routes_[r]->Increment();
}

Deadline Assessor::DeadlineFor(const grpc::CallbackServerContext& context) const {
  const Deadline client = context.deadline();
  const Deadline now = std::chrono::system_clock::now();
  // An unset deadline reads as a time centuries away.
  if (client > now + std::chrono::hours(24 * 365)) return now + options_.backend_timeout;
  return client;
}

void Assessor::Run(std::vector<AssessItem*> items, Deadline deadline, std::function<void()> done) {
  std::make_shared<Job>(this, std::move(items), deadline, std::move(done))->Start();
}

void Assessor::RunChunked(std::vector<AssessItem*> items, Deadline deadline, std::function<void()> done) {
  std::make_shared<ChunkedRun>(this, std::move(items), deadline, std::move(done))->Start();
}

}  // namespace grace::services::orchestrator
