#include "services/orchestrator/interaction.h"

#include "common/store/store_spec.h"

#include <chrono>
#include <cstdint>
#include <set>

#include <spdlog/spdlog.h>

#include "common/api/convert.h"
#include "common/api/scores.h"

namespace grace::services::orchestrator {
namespace {

struct AutoencoderWhatif
    : BackendMethod<Backend::kAutoencoder, grace::v1::WhatifRequest, grace::v1::WhatifResponse> {
  static void Start(Backends& b, grpc::ClientContext* c, const Request* q, Response* r, GrpcDone done) {
    b.autoencoder().async()->Whatif(c, q, r, std::move(done));
  }
};

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Keeps the scores of the actions the item asked for, in its order.
void KeepActions(const std::vector<core::Action>& actions,
                 google::protobuf::RepeatedPtrField<grace::v1::ActionScore>* scores) {
  // Most items ask for every action in the autoencoder's order: when the
  // scores already are the actions in order, each a distinct action, the
  // loop below would rebuild the same list; skip its copies (two message
  // allocations per score, the orchestrator's largest cost on this path).
  if (scores->size() == static_cast<int>(actions.size())) {
    uint64_t seen = 0;
    bool same = true;
    for (int i = 0; same && i < scores->size(); ++i) {
      const int a = static_cast<int>(scores->Get(i).action());
      same = a >= 0 && a < 64 && (seen & (uint64_t{1} << a)) == 0 &&
             scores->Get(i).action() == api::ActionToProto(actions[static_cast<size_t>(i)]);
      if (same) seen |= uint64_t{1} << a;
    }
    if (same) return;
  }
  google::protobuf::RepeatedPtrField<grace::v1::ActionScore> kept;
  for (core::Action a : actions) {
    const auto proto = api::ActionToProto(a);
    for (const auto& s : *scores) {
      if (s.action() == proto) *kept.Add() = s;
    }
  }
  scores->Swap(&kept);
}

std::string_view CategoryKey(int c) { return core::Categories()[static_cast<size_t>(c)].key; }

}  // namespace

StatusOr<std::unique_ptr<Interaction>> Interaction::Create(Backends* backends, InteractionOptions options,
                                                           prometheus::Registry* registry) {
  if (options.max_questions < 1 || options.max_questions > core::kCategoryCount) {
    return InvalidArgument("--max-questions " + std::to_string(options.max_questions) + " is outside 1..7");
  }
  if (options.recall.k < 1) return InvalidArgument("--memory-k " + std::to_string(options.recall.k) + " must be >= 1");
  if (!(options.recall.max_distance > 0)) {
    return InvalidArgument("--memory-max-distance " + std::to_string(options.recall.max_distance) + " must be > 0");
  }
  if (options.max_user_id_bytes < 1) {
    return InvalidArgument("--max-user-id-bytes " + std::to_string(options.max_user_id_bytes) + " must be >= 1");
  }
  std::string password;
  if (!options.memory_password_file.empty()) {
    GRACE_ASSIGN_OR_RETURN(password,
                           store::ReadPasswordFile(options.memory_password_file, "--memory-password-file"));
  }
  GRACE_ASSIGN_OR_RETURN(auto store, memory::OpenMemoryStore(options.memory, options.limits, "--memory",
                                                             "grace:memory:", std::move(password)));
  return std::unique_ptr<Interaction>(new Interaction(backends, std::move(options), std::move(store), registry));
}

Interaction::Interaction(Backends* backends, InteractionOptions options, std::unique_ptr<memory::MemoryStore> store,
                         prometheus::Registry* registry)
    : backends_(backends), options_(std::move(options)), store_(std::move(store)) {
  if (registry == nullptr) return;
  auto& asked = prometheus::BuildCounter()
                    .Name("grace_questions_asked_total")
                    .Help("Uncertain scenes whose first (best) question was this category")
                    .Register(*registry);
  auto& answers = prometheus::BuildCounter()
                      .Name("grace_answers_received_total")
                      .Help("Explanation labels received in Assess requests, by category and pole")
                      .Register(*registry);
  for (int c = 0; c < core::kCategoryCount; ++c) {
    const std::string key(CategoryKey(c));
    asked_[c] = &asked.Add({{"category", key}});
    answers_[c][0] = &answers.Add({{"category", key}, {"pole", "positive"}});
    answers_[c][1] = &answers.Add({{"category", key}, {"pole", "negative"}});
  }
  auto& lookups = prometheus::BuildCounter()
                      .Name("grace_memory_lookups_total")
                      .Help("Preference-memory lookups for uncertain scenes without explanation")
                      .Register(*registry);
  memory_hit_ = &lookups.Add({{"result", "hit"}});
  memory_miss_ = &lookups.Add({{"result", "miss"}});
  memory_error_ = &lookups.Add({{"result", "error"}});
  auto& writes = prometheus::BuildCounter()
                     .Name("grace_memory_writes_total")
                     .Help("Explanations remembered in the preference memory")
                     .Register(*registry);
  write_ok_ = &writes.Add({{"result", "ok"}});
  write_error_ = &writes.Add({{"result", "error"}});
  questions_failed_ = &prometheus::BuildCounter()
                           .Name("grace_questions_failed_total")
                           .Help("Groups whose question ranking (autoencoder Whatif) failed")
                           .Register(*registry)
                           .Add({});
}

Status Interaction::Check(const grace::v1::AssessRequest& request) const {
  if (static_cast<int>(request.user_id().size()) > options_.max_user_id_bytes) {
    return InvalidArgument("user_id has " + std::to_string(request.user_id().size()) + " bytes, more than " +
                           std::to_string(options_.max_user_id_bytes) + " (--max-user-id-bytes)");
  }
  return Status::Ok();
}

bool Interaction::WantsFeatures(const std::vector<AssessItem*>& items) const {
  if (!store_) return false;
  for (const AssessItem* item : items) {
    if (!item->request->user_id().empty()) return true;
  }
  return false;
}

bool Interaction::Recall(AssessItem* item) {
  if (!store_ || item->request->user_id().empty() || item->gate_features.empty()) return false;
  const int64_t now = NowUnixMs();
  auto memories = store_->List(item->request->user_id(), now);
  if (!memories.ok()) {
    spdlog::warn("preference memory {}: {}", store_->location(), memories.status().message());
    Count(memory_error_);
    return false;
  }
  const auto recalled = memory::Recall(*memories, item->gate_features, now, options_.recall);
  if (!recalled) {
    Count(memory_miss_);
    return false;
  }
  Count(memory_hit_);
  item->explanation.Clear();
  api::LabelsToProto(recalled->labels, std::nullopt, &item->explanation);
  item->memory_ids = recalled->ids;
  item->explanation_source = grace::v1::EXPLANATION_SOURCE_MEMORY;
  return true;
}

void Interaction::Ask(std::vector<AssessItem*> items, const CallScope& scope, std::function<void()> done) {
  if (!options_.questions || items.empty()) return done();
  // The autoencoder needs every slot's LLM score: items that asked for a
  // subset get one full Score call first (as a correction does).
  std::vector<AssessItem*> partial;
  for (AssessItem* item : items) {
    if (item->llm_scores.FirstMissing()) partial.push_back(item);
  }
  if (partial.empty()) return Rank(std::move(items), scope, std::move(done));
  auto call = std::make_shared<BackendCall<LlmScore>>();
  for (AssessItem* item : partial) api::SceneToProto(item->scene, call->request.add_scenes());
  call->request.set_omit_top_k(true);
  Invoke(*backends_, scope, call,
         [this, items = std::move(items), partial, scope, done = std::move(done)](auto& answered) mutable {
           if (answered.status.ok() && answered.response.results_size() == static_cast<int>(partial.size())) {
             for (size_t i = 0; i < partial.size(); ++i) {
               api::ReadAnsweredScores(answered.response.results(static_cast<int>(i)).scores(),
                                       &partial[i]->llm_scores);
             }
           }
           Rank(std::move(items), scope, std::move(done));
         });
}

void Interaction::Rank(std::vector<AssessItem*> items, const CallScope& scope, std::function<void()> done) {
  std::vector<AssessItem*> ready;
  for (AssessItem* item : items) {
    if (!item->llm_scores.FirstMissing()) ready.push_back(item);
  }
  if (ready.empty()) return done();
  auto call = std::make_shared<BackendCall<AutoencoderWhatif>>();
  for (AssessItem* item : ready) {
    api::SlotScoresToProto(item->llm_scores, call->request.add_items()->mutable_llm_scores());
  }
  Invoke(*backends_, scope, call, [this, ready = std::move(ready), done = std::move(done)](auto& answered) {
    if (!answered.status.ok() || answered.response.items_size() != static_cast<int>(ready.size())) {
      Count(questions_failed_);
      spdlog::debug("no questions: {}", answered.status.ok() ? "autoencoder answered a wrong item count"
                                                             : answered.status.message());
      return done();
    }
    for (size_t i = 0; i < ready.size(); ++i) {
      AssessItem* item = ready[i];
      const auto& out = answered.response.items(static_cast<int>(i));
      auto* questions = item->response->mutable_questions();
      for (int q = 0; q < out.questions_size() && q < options_.max_questions; ++q) {
        auto* question = questions->Add();
        *question = out.questions(q);
        for (auto& answer : *question->mutable_answers()) KeepActions(item->actions, answer.mutable_scores());
      }
      if (questions->size() > 0) {
        const int c = static_cast<int>(questions->Get(0).category()) - 1;
        if (c >= 0 && c < core::kCategoryCount) Count(asked_[c]);
      }
    }
    done();
  });
}

void Interaction::Finish(const std::vector<AssessItem*>& items) {
  const int64_t now = NowUnixMs();
  for (const AssessItem* item : items) {
    if (!item->status.ok() || item->explanation_source == grace::v1::EXPLANATION_SOURCE_MEMORY) continue;
    if (item->explanation.empty() || item->explanation.size() != core::kCategoryCount) continue;
    for (const auto& label : item->explanation) {
      const int c = static_cast<int>(label.category()) - 1;
      if (c < 0 || c >= core::kCategoryCount || label.pole() == grace::v1::POLE_NEUTRAL) continue;
      Count(answers_[c][label.pole() == grace::v1::POLE_POSITIVE ? 0 : 1]);
    }
    if (!store_ || item->request->user_id().empty() || item->gate_features.empty()) continue;
    memory::MemoryRecord record;
    record.id = memory::NewMemoryId();
    record.user_id = item->request->user_id();
    record.scene_id = item->scene.id;
    record.features = item->gate_features;
    record.created_unix_ms = now;
    auto labels = api::LabelsFromProto(item->explanation, "explanation");
    if (!labels.ok()) continue;
    record.labels = *labels;
    const Status s = store_->Add(record);
    if (!s.ok()) spdlog::warn("preference memory {}: {}", store_->location(), s.message());
    Count(s.ok() ? write_ok_ : write_error_);
  }
}

StatusOr<int64_t> Interaction::Forget(const std::string& user_id) {
  if (!store_) return FailedPrecondition("preference memory is off; start the orchestrator with --memory sqlite:PATH or redis://HOST:PORT");
  if (user_id.empty()) return InvalidArgument("user_id is empty");
  return store_->Forget(user_id);
}

StatusOr<std::vector<memory::MemoryRecord>> Interaction::List(const std::string& user_id) {
  if (!store_) return FailedPrecondition("preference memory is off; start the orchestrator with --memory sqlite:PATH or redis://HOST:PORT");
  if (user_id.empty()) return InvalidArgument("user_id is empty");
  return store_->List(user_id, NowUnixMs());
}

}  // namespace grace::services::orchestrator
