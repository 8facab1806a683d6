#include "services/orchestrator/stack_model_info.h"

#include <algorithm>
#include <memory>
#include <mutex>
#include <string>

#include "common/api/model_info.h"

namespace grace::services::orchestrator {
namespace {

// What the three answers add up to; the last one to arrive fills the
// response.
struct Collected {
  std::mutex mu;
  int pending = kBackendCount;
  api::ModelDetails details;
  int64_t started_at_unix_ms = 0;
  grace::v1::ModelInfo* response = nullptr;
  std::function<void()> done;

  void Add(Backend backend, const std::string& target, const Status& status, const grace::v1::ModelInfo& info) {
    std::lock_guard<std::mutex> lock(mu);
    const std::string name(BackendName(backend));
    details[name + "_target"] = target;
    if (status.ok()) {
      details[name + "_model_id"] = info.model_id();
      details[name + "_build_version"] = info.build_version();
    } else {
      details[name + "_error"] = status.message();
    }
    if (--pending > 0) return;
    auto id = [&](const std::string& backend_name) {
      auto it = details.find(backend_name + "_model_id");
      return it == details.end() ? std::string("?") : it->second;
    };
    api::FillModelInfo("orchestrator", "gate=" + id("gate") + ";llm=" + id("llm") + ";autoencoder=" + id("autoencoder"),
                       started_at_unix_ms, details, response);
    done();
  }
};

template <Backend B>
void AskModelInfo(Backends& backends, Deadline deadline, const std::shared_ptr<Collected>& collected) {
  auto call = std::make_shared<BackendCall<BackendModelInfo<B>>>();
  Invoke(backends, deadline, std::move(call), [collected, target = backends.target(B)](auto& answered) {
    collected->Add(B, target, answered.status, answered.response);
  });
}

}  // namespace

void CollectModelInfo(Backends& backends, Deadline deadline, int64_t started_at_unix_ms,
                      grace::v1::ModelInfo* response, std::function<void()> done) {
  auto collected = std::make_shared<Collected>();
  collected->started_at_unix_ms = started_at_unix_ms;
  collected->response = response;
  collected->done = std::move(done);
  deadline = std::min(deadline, std::chrono::system_clock::now() + std::chrono::seconds(2));
  AskModelInfo<Backend::kGate>(backends, deadline, collected);
  AskModelInfo<Backend::kLlm>(backends, deadline, collected);
  AskModelInfo<Backend::kAutoencoder>(backends, deadline, collected);
}

}  // namespace grace::services::orchestrator
