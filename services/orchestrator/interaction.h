// The interactive part of Assess (beyond the paper): on an uncertain scene
// without an explanation, the yes/no questions ranked by value of
// information (the autoencoder's Whatif); the preference memory that
// remembers each user's explanations and corrects a later similar scene of
// the same user from them. GroupAssessment calls it through a few hooks;
// the domain logic is in common/memory and common/ml/nn/whatif.
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/registry.h>

#include "common/memory/memory_store.h"
#include "common/memory/recall.h"
#include "services/orchestrator/assess_item.h"
#include "services/orchestrator/backend_call.h"
#include "services/orchestrator/backends.h"

namespace grace::services::orchestrator {

struct InteractionOptions {
  // Rank questions on ROUTE_UNCERTAIN_NEEDS_EXPLANATION (one Whatif call
  // per group).
  bool questions = true;
  // Questions returned per scene, best first (1..7).
  int max_questions = 7;
  // none | sqlite:PATH | redis://[:PASSWORD@]HOST:PORT[/DB]
  std::string memory = "none";
  // A file whose first line is the Redis password, for a spec without one.
  std::string memory_password_file;
  memory::MemoryLimits limits;
  memory::RecallOptions recall;
  // Longest AssessRequest.user_id accepted.
  int max_user_id_bytes = 256;
};

class Interaction {
 public:
  // Opens the memory store the options name; registry may be null.
  static StatusOr<std::unique_ptr<Interaction>> Create(Backends* backends, InteractionOptions options,
                                                       prometheus::Registry* registry);

  const InteractionOptions& options() const { return options_; }
  bool has_memory() const { return store_ != nullptr; }

  // INVALID_ARGUMENT naming user_id when it is too long.
  Status Check(const grace::v1::AssessRequest& request) const;
  // True when the gate should send its scaled features for this group (some
  // item has a user id and memory is on).
  bool WantsFeatures(const std::vector<AssessItem*>& items) const;
  // An uncertain item without explanation: true when its user's memory has
  // similar scenes; then item->explanation holds the recalled labels and
  // item->memory_ids the memories used.
  bool Recall(AssessItem* item);
  // Writes ranked questions to the items (ROUTE_UNCERTAIN_NEEDS_EXPLANATION)
  // with one Whatif call (after one Score call for the items that asked for
  // some actions only); a failure leaves them without questions (the route
  // stands) and is counted. done runs once.
  void Ask(std::vector<AssessItem*> items, const CallScope& scope, std::function<void()> done);
  // After the group: remembers the request explanations of items with a
  // user id, counts answers and questions.
  void Finish(const std::vector<AssessItem*>& items);

  // ForgetUser / ListMemory.
  StatusOr<int64_t> Forget(const std::string& user_id);
  StatusOr<std::vector<memory::MemoryRecord>> List(const std::string& user_id);

 private:
  Interaction(Backends* backends, InteractionOptions options, std::unique_ptr<memory::MemoryStore> store,
              prometheus::Registry* registry);
  // Ask's second step: one Whatif call for the items with every slot scored.
  void Rank(std::vector<AssessItem*> items, const CallScope& scope, std::function<void()> done);
  void Count(prometheus::Counter* c) {
    if (c != nullptr) c->Increment();
  }

  Backends* backends_;
  InteractionOptions options_;
  std::unique_ptr<memory::MemoryStore> store_;
  // grace_questions_asked_total{category} (the first question of a scene),
  // grace_answers_received_total{category,pole},
  // grace_memory_lookups_total{result=hit|miss|error},
  // grace_memory_writes_total{result=ok|error},
  // grace_questions_failed_total.
  std::array<prometheus::Counter*, 7> asked_{};
  std::array<std::array<prometheus::Counter*, 2>, 7> answers_{};
  prometheus::Counter *memory_hit_ = nullptr, *memory_miss_ = nullptr, *memory_error_ = nullptr;
  prometheus::Counter *write_ok_ = nullptr, *write_error_ = nullptr, *questions_failed_ = nullptr;
};

}  // namespace grace::services::orchestrator
