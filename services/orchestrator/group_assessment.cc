#include "services/orchestrator/group_assessment.h"

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "common/api/convert.h"
#include "common/api/scores.h"
#include "services/orchestrator/assessor.h"
#include "services/orchestrator/interaction.h"

namespace grace::services::orchestrator {
namespace {

std::string ActionName(core::Action a) { return grace::v1::Action_Name(api::ActionToProto(a)); }

bool SameActions(const grace::v1::AssessRequest& a, const grace::v1::AssessRequest& b) {
  if (a.actions_size() != b.actions_size()) return false;
  for (int i = 0; i < a.actions_size(); ++i) {
    if (a.actions(i) != b.actions(i)) return false;
  }
  return true;
}

// One group of items going through the stages; owned by the callbacks in
// flight (shared_ptr), finished exactly once.
class GroupAssessment : public std::enable_shared_from_this<GroupAssessment> {
 public:
  GroupAssessment(Assessor* assessor, std::vector<AssessItem*> items, const CallScope& scope, std::function<void()> done)
      : assessor_(assessor), backends_(assessor->backends()), items_(std::move(items)), scope_(scope),
        done_(std::move(done)) {}

  // Stage 1: validation, then Classify and Score for the valid items.
  void Start() {
    for (AssessItem* item : items_) {
      item->Reset();
      item->status = PrepareItem(item, assessor_->options().item_limits);
      if (item->status.ok() && interaction_) item->status = interaction_->Check(*item->request);
      if (item->status.ok()) valid_.push_back(item);
    }
    if (valid_.empty()) return Finish();
    auto self = shared_from_this();
    first_stage_pending_.store(2);

    gate_call_ = std::make_shared<BackendCall<GateClassify>>();
    llm_call_ = std::make_shared<BackendCall<LlmScore>>();
    auto& classify = gate_call_->request;
    auto& score = llm_call_->request;
    classify.mutable_scenes()->Reserve(static_cast<int>(valid_.size()));
    score.mutable_scenes()->Reserve(static_cast<int>(valid_.size()));
    score.set_omit_top_k(true);  // the routes need expected scores only
    bool same_actions = true;
    for (AssessItem* item : valid_) {
      api::SceneToProto(item->scene, classify.add_scenes());
      *score.add_scenes() = classify.scenes(classify.scenes_size() - 1);
      same_actions = same_actions && SameActions(*item->request, *valid_.front()->request);
    }
    // One actions list serves the whole group; mixed lists ask for every
    // action and keep the ones each item wants.
    if (same_actions) *score.mutable_actions() = valid_.front()->request->actions();
    if (interaction_) classify.set_return_scaled_features(interaction_->WantsFeatures(valid_));
    Invoke(backends_, scope_, gate_call_, [self](auto&) { self->JoinFirstStage(); });
    Invoke(backends_, scope_, llm_call_, [self](auto&) { self->JoinFirstStage(); });
  }

 private:
  void JoinFirstStage() {
    if (first_stage_pending_.fetch_sub(1, std::memory_order_acq_rel) != 1) return;
    const auto gate = std::move(gate_call_);
    const auto llm = std::move(llm_call_);
    if (!gate->status.ok() || !llm->status.ok()) {
      const bool gate_failed = !gate->status.ok();
      const grpc::StatusCode code = gate_failed ? gate->code : llm->code;
      if (code == grpc::StatusCode::INVALID_ARGUMENT && valid_.size() > 1) return SplitFirstStage();
      return FailAndFinish(gate_failed ? gate->status : llm->status);
    }
    const auto& classified = gate->response;
    const auto& scored = llm->response;
    const int n = static_cast<int>(valid_.size());
    if (classified.results_size() != n || scored.results_size() != n) {
      return FailAndFinish(Internal("backends answered " + std::to_string(classified.results_size()) +
                                    " (gate) and " + std::to_string(scored.results_size()) + " (llm) results for " +
                                    std::to_string(n) + " scenes"));
    }
    // --ask-rate: the threshold for this gate model, when known.
    AskRate& ask_rate = assessor_->ask_rate();
    const std::optional<double> ask_threshold = ask_rate.Threshold(classified.model_id());
    for (int i = 0; i < n; ++i) {
      AssessItem* item = valid_[i];
      api::ReadAnsweredScores(scored.results(i).scores(), &item->llm_scores);
      if (const auto missing = item->llm_scores.FirstMissing(item->actions)) {
        item->status = Internal("llm answered scene " + item->scene.id + " without " + ActionName(*missing));
        continue;
      }
      // Fail closed: a NaN p_uncertain or a label this build does not know
      // must not read as CERTAIN (the robot would act on unchecked scores).
      const auto& gated = classified.results(i);
      const grace::v1::Certainty label = gated.label();
      if (!(gated.p_uncertain() >= 0.0 && gated.p_uncertain() <= 1.0) ||
          (label != grace::v1::CERTAINTY_CERTAIN && label != grace::v1::CERTAINTY_UNCERTAIN)) {
        item->status = Internal("gate backend (--gate " + backends_.target(Backend::kGate) + ") answered scene '" +
                                item->scene.id + "' with p_uncertain " + std::to_string(gated.p_uncertain()) +
                                " and label " + std::to_string(static_cast<int>(label)) +
                                "; expected a probability and CERTAINTY_CERTAIN or CERTAINTY_UNCERTAIN");
        continue;
      }
      auto* r = item->response;
      r->set_scene_id(item->scene.id);
      r->set_p_uncertain(gated.p_uncertain());
      r->set_gate_model_id(classified.model_id());
      r->set_llm_model_id(scored.model_id());
      api::SlotScoresToProto(item->llm_scores, item->actions, r->mutable_llm_scores());
      const auto& features = classified.results(i).scaled_features();
      item->gate_features.assign(features.begin(), features.end());
      bool certain = label == grace::v1::CERTAINTY_CERTAIN;
      if (ask_threshold) {
        certain = !(gated.p_uncertain() >= *ask_threshold);
      } else if (ask_rate.enabled()) {
        ask_rate.CountFallback();
      }
      if (certain) {
        r->set_route(grace::v1::ROUTE_CERTAIN);
        *r->mutable_final_scores() = r->llm_scores();
      } else if (!item->has_explanation() && !(interaction_ && interaction_->Recall(item))) {
        r->set_route(grace::v1::ROUTE_UNCERTAIN_NEEDS_EXPLANATION);
        *r->mutable_final_scores() = r->llm_scores();
        r->set_provisional(true);
        r->set_explanation_request(ExplanationRequestText(item->scene));
        to_ask_.push_back(item);
      } else {
        to_correct_.push_back(item);
      }
    }
    if (to_correct_.empty()) return Finish();
    PrepareCorrection();
  }

  // Some scene of the group was refused: ask again one scene at a time, so
  // only that scene fails.
  void SplitFirstStage() {
    auto self = shared_from_this();
    auto remaining = std::make_shared<std::atomic<int>>(static_cast<int>(valid_.size()));
    for (AssessItem* item : valid_) {
      auto single = std::make_shared<GroupAssessment>(assessor_, std::vector<AssessItem*>{item}, scope_,
                                                      [self, remaining] {
                                                        if (remaining->fetch_sub(1, std::memory_order_acq_rel) == 1) {
                                                          self->FinishWithoutRecount();
                                                        }
                                                      });
      single->Start();
    }
  }

  // Stage 2: labels for free text, full LLM score vectors for items that
  // asked for a subset of actions (the autoencoder needs all of them).
  void PrepareCorrection() {
    auto self = shared_from_this();
    std::map<std::string, std::vector<AssessItem*>> texts;
    std::vector<AssessItem*> need_scores;
    for (AssessItem* item : to_correct_) {
      if (item->has_text_only()) texts[item->request->explanation().text()].push_back(item);
      if (item->llm_scores.FirstMissing()) need_scores.push_back(item);
    }
    const int calls = static_cast<int>(texts.size()) + (need_scores.empty() ? 0 : 1);
    if (calls == 0) return RunCorrect();
    second_stage_pending_.store(calls);
    for (auto& [text, group] : texts) {
      auto call = std::make_shared<BackendCall<LlmLabelExplanation>>();
      call->request.set_text(text);
      Invoke(backends_, scope_, call, [self, group = std::move(group)](auto& answered) {
        self->ApplyLabels(answered, group);
        self->JoinSecondStage();
      });
    }
    if (!need_scores.empty()) {
      auto call = std::make_shared<BackendCall<LlmScore>>();
      for (AssessItem* item : need_scores) api::SceneToProto(item->scene, call->request.add_scenes());
      call->request.set_omit_top_k(true);
      Invoke(backends_, scope_, call, [self, need_scores](auto& answered) {
        self->ApplyFullScores(answered, need_scores);
        self->JoinSecondStage();
      });
    }
  }

  void ApplyLabels(const BackendCall<LlmLabelExplanation>& call, const std::vector<AssessItem*>& group) {
    Status failure = call.status;
    google::protobuf::RepeatedPtrField<grace::v1::ExplanationLabel> labels;
    if (failure.ok()) {
      const Status read = api::CanonicalLabels(call.response.explanation().labels(),
                                               "LabelExplanation.explanation.labels",
                                               api::LabelProbability::kKeepGiven, &labels);
      if (!read.ok()) failure = Internal("llm labelled the explanation text badly: " + read.message());
    }
    std::lock_guard<std::mutex> lock(second_stage_mu_);
    for (AssessItem* item : group) {
      if (failure.ok()) {
        item->explanation = labels;
      } else if (item->status.ok()) {
        item->status = failure;
      }
    }
  }

  void ApplyFullScores(const BackendCall<LlmScore>& call, const std::vector<AssessItem*>& group) {
    Status failure = call.status;
    if (failure.ok() && call.response.results_size() != static_cast<int>(group.size())) {
      failure = Internal("llm answered " + std::to_string(call.response.results_size()) + " results for " +
                         std::to_string(group.size()) + " scenes");
    }
    std::lock_guard<std::mutex> lock(second_stage_mu_);
    for (size_t i = 0; i < group.size(); ++i) {
      if (failure.ok()) {
        api::ReadAnsweredScores(call.response.results(static_cast<int>(i)).scores(), &group[i]->llm_scores);
      } else if (group[i]->status.ok()) {
        group[i]->status = failure;
      }
    }
  }

  void JoinSecondStage() {
    if (second_stage_pending_.fetch_sub(1, std::memory_order_acq_rel) != 1) return;
    RunCorrect();
  }

  // Stage 3: one Correct call for the group (scene by scene if refused).
  void RunCorrect() {
    std::vector<AssessItem*> ready;
    for (AssessItem* item : to_correct_) {
      if (!item->status.ok()) continue;
      if (const auto missing = item->llm_scores.FirstMissing()) {
        item->status = Internal("llm gave no score for " + ActionName(*missing) + " of scene " + item->scene.id);
        continue;
      }
      ready.push_back(item);
    }
    if (ready.empty()) return Finish();
    corrections_pending_.store(1);
    Correct(std::move(ready), /*may_split=*/true);
  }

  void Correct(std::vector<AssessItem*> group, bool may_split) {
    auto self = shared_from_this();
    auto call = std::make_shared<BackendCall<AutoencoderCorrect>>();
    call->request.mutable_items()->Reserve(static_cast<int>(group.size()));
    for (AssessItem* item : group) {
      auto* input = call->request.add_items();
      api::SlotScoresToProto(item->llm_scores, input->mutable_llm_scores());
      *input->mutable_explanation()->mutable_labels() = item->explanation;
    }
    Invoke(backends_, scope_, call, [self, group = std::move(group), may_split](auto& answered) {
      self->ApplyCorrection(answered, group, may_split);
    });
  }

  void ApplyCorrection(const BackendCall<AutoencoderCorrect>& call, const std::vector<AssessItem*>& group,
                       bool may_split) {
    // FAILED_PRECONDITION: some scene does not fit the loaded autoencoder
    // (8 vs 9 actions); asked one by one, only those scenes fail.
    const bool per_scene =
        call.code == grpc::StatusCode::INVALID_ARGUMENT || call.code == grpc::StatusCode::FAILED_PRECONDITION;
    if (per_scene && may_split && group.size() > 1) {
      corrections_pending_.fetch_add(static_cast<int>(group.size()), std::memory_order_acq_rel);
      for (AssessItem* item : group) Correct({item}, false);
      return JoinCorrect();
    }
    Status failure = call.status;
    if (failure.ok() && call.response.items_size() != static_cast<int>(group.size())) {
      failure = Internal("autoencoder answered " + std::to_string(call.response.items_size()) + " items for " +
                         std::to_string(group.size()));
    }
    for (size_t i = 0; i < group.size(); ++i) {
      AssessItem* item = group[i];
      if (!failure.ok()) {
        item->status = failure;
        continue;
      }
      core::SlotScores corrected(item->llm_scores.kind(), item->llm_scores.using_circle());
      api::ReadAnsweredScores(call.response.items(static_cast<int>(i)).corrected_scores(), &corrected);
      if (const auto missing = corrected.FirstMissing(item->actions)) {
        item->status = Internal("autoencoder gave no corrected score for " + ActionName(*missing) + " of scene " +
                                item->scene.id);
        continue;
      }
      auto* r = item->response;
      r->set_route(grace::v1::ROUTE_UNCERTAIN_CORRECTED);
      api::SlotScoresToProto(corrected, item->actions, r->mutable_corrected_scores());
      *r->mutable_final_scores() = r->corrected_scores();
      r->set_autoencoder_model_id(call.response.model_id());
      *r->mutable_explanation_used() = item->explanation;
      r->set_explanation_source(item->explanation_source);
      for (const std::string& id : item->memory_ids) r->add_memory_ids(id);
    }
    JoinCorrect();
  }

  void JoinCorrect() {
    if (corrections_pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) Finish();
  }

  void FailAndFinish(const Status& failure) {
    for (AssessItem* item : valid_) item->status = failure;
    Finish();
  }

  void Finish() {
    // Questions for the scenes that ask, then memory: the last stages.
    if (interaction_ && !to_ask_.empty()) {
      auto self = shared_from_this();
      std::vector<AssessItem*> ask;
      ask.swap(to_ask_);
      return interaction_->Ask(std::move(ask), scope_, [self] { self->Finish(); });
    }
    if (interaction_) interaction_->Finish(items_);
    for (AssessItem* item : items_) {
      if (item->status.ok()) {
        assessor_->CountRoute(item->response->route());
      } else {
        // The id an operator looks for in the four services' logs.
        item->status = Status(item->status.code(), item->status.message() + rpc::RequestIdSuffix(scope_.request_id));
        item->response->Clear();
        // An id over the limit is not echoed (it is what the error is about).
        const std::string& id = item->request->scene().scene_id();
        if (id.size() <= assessor_->options().item_limits.max_scene_id_bytes) item->response->set_scene_id(id);
        api::StatusToProto(item->status, item->response->mutable_error());
      }
    }
    FinishWithoutRecount();
  }

  // After a split the single-scene assessments have finished (and counted)
  // every item.
  void FinishWithoutRecount() {
    auto done = std::move(done_);
    done();
  }

  Assessor* assessor_;
  Backends& backends_;
  std::vector<AssessItem*> items_;
  CallScope scope_;
  std::function<void()> done_;
  std::vector<AssessItem*> valid_;       // passed validation
  std::vector<AssessItem*> to_correct_;  // uncertain, with an explanation
  std::vector<AssessItem*> to_ask_;      // uncertain, asking a person
  Interaction* interaction_ = assessor_->interaction();
  std::atomic<int> first_stage_pending_{0};
  std::atomic<int> second_stage_pending_{0};
  // The label and score calls of stage 2 answer on different gRPC threads
  // and may both fail the same item: its status is written under this lock
  // (the first failure wins).
  std::mutex second_stage_mu_;
  std::atomic<int> corrections_pending_{0};
  std::shared_ptr<BackendCall<GateClassify>> gate_call_;
  std::shared_ptr<BackendCall<LlmScore>> llm_call_;
};

}  // namespace

void AssessGroup(Assessor* assessor, std::vector<AssessItem*> items, const CallScope& scope, std::function<void()> done) {
  std::make_shared<GroupAssessment>(assessor, std::move(items), scope, std::move(done))->Start();
}

}  // namespace grace::services::orchestrator
