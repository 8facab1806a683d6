// What every backend call made for one client call inherits: the deadline,
// the request id (x-request-id, common/rpc/request_id.h) and the client's
// cancellation. A client that cancels (or whose deadline passes) cancels the
// gate, llm and autoencoder calls still running for it, so grace-llm stops
// its HTTP request instead of paying for an answer nobody reads.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>

#include <grpcpp/grpcpp.h>

namespace grace::services::orchestrator {

using Deadline = std::chrono::system_clock::time_point;

// The backend calls of one client call, cancelled together.
class CallCancellation {
 public:
  // Cancels every registered call, and every call registered later.
  void Cancel();
  bool cancelled() const;
  // Registers a backend call's context until Unregister(id); 0 when the
  // client call is already cancelled (the backend call must not start).
  // Weak: a cancel keeps the context alive only while it cancels it.
  uint64_t Register(std::weak_ptr<grpc::ClientContext> context);
  void Unregister(uint64_t id);

 private:
  mutable std::mutex mu_;
  bool cancelled_ = false;
  uint64_t next_id_ = 1;
  std::unordered_map<uint64_t, std::weak_ptr<grpc::ClientContext>> contexts_;
};

struct CallScope {
  // Only a deadline: no id, not cancellable (internal calls, tests).
  CallScope(Deadline d) : deadline(d) {}  // NOLINT(google-explicit-constructor): a deadline is a scope
  CallScope(Deadline d, std::string id, std::shared_ptr<CallCancellation> c)
      : deadline(d), request_id(std::move(id)), cancellation(std::move(c)) {}

  Deadline deadline;
  std::string request_id;                         // "" = none
  std::shared_ptr<CallCancellation> cancellation;  // null = not cancellable
};

}  // namespace grace::services::orchestrator
