#include "services/orchestrator/call_scope.h"

#include <vector>

namespace grace::services::orchestrator {

void CallCancellation::Cancel() {
  std::vector<std::shared_ptr<grpc::ClientContext>> live;
  {
    std::lock_guard<std::mutex> lock(mu_);
    cancelled_ = true;
    for (auto& [id, context] : contexts_) {
      if (auto c = context.lock()) live.push_back(std::move(c));
    }
  }
  // Outside the lock: a cancelled call's callback may run inline and
  // unregister itself.
  for (auto& context : live) context->TryCancel();
}

bool CallCancellation::cancelled() const {
  std::lock_guard<std::mutex> lock(mu_);
  return cancelled_;
}

uint64_t CallCancellation::Register(std::weak_ptr<grpc::ClientContext> context) {
  std::lock_guard<std::mutex> lock(mu_);
  if (cancelled_) return 0;
  const uint64_t id = next_id_++;
  contexts_.emplace(id, std::move(context));
  return id;
}

void CallCancellation::Unregister(uint64_t id) {
  std::lock_guard<std::mutex> lock(mu_);
  contexts_.erase(id);
}

}  // namespace grace::services::orchestrator
