// The orchestrator's three backends: one channel and stub each (reused by
// every call; round_robin over the addresses, retries on UNAVAILABLE from
// common/rpc/channel.h), their metrics, and the messages that say which
// backend failed and which flag configures it.
#pragma once

#include <array>
#include <condition_variable>
#include <mutex>
#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <unordered_map>

#include <grpcpp/grpcpp.h>
#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include "common/core/status.h"
#include "common/rpc/transport_security.h"
#include "grace/v1/autoencoder.grpc.pb.h"
#include "grace/v1/gate.grpc.pb.h"
#include "grace/v1/llm.grpc.pb.h"

namespace grace::services::orchestrator {

struct BackendTargets {
  std::string gate = "127.0.0.1:7101";
  std::string llm = "127.0.0.1:7102";
  std::string autoencoder = "127.0.0.1:7103";
  // One client identity towards all three backends (--tls-ca,
  // --tls-client-cert, --tls-client-key, --token-file, --tls-server-name).
  rpc::ChannelSecurityOptions security{};
};

enum class Backend { kGate = 0, kLlm = 1, kAutoencoder = 2 };
inline constexpr int kBackendCount = 3;
// "gate", "llm", "autoencoder" (the metrics label).
std::string_view BackendName(Backend backend);

class Backends {
 public:
  // registry may be null (no metrics).
  static StatusOr<std::unique_ptr<Backends>> Create(const BackendTargets& targets,
                                                    prometheus::Registry* registry);

  grace::v1::GateService::Stub& gate() { return *gate_; }
  grace::v1::LlmService::Stub& llm() { return *llm_; }
  grace::v1::AutoencoderService::Stub& autoencoder() { return *autoencoder_; }
  const std::string& target(Backend backend) const { return targets_[static_cast<int>(backend)]; }

  // grace_orchestrator_backend_requests_total{backend,code} and
  // grace_orchestrator_backend_duration_seconds{backend}.
  void Observe(Backend backend, grpc::StatusCode code, std::chrono::steady_clock::duration elapsed);

  // A failed backend call as the orchestrator's client should see it: the
  // backend, the flag that configures it, and what to do.
  Status Describe(Backend backend, const grpc::Status& status) const;

  // Held by every backend call while it exists. Callbacks of backend calls
  // run on gRPC threads and may still be unwinding (destroying their
  // contexts) after the client got its answer; ~Backends cancels the calls
  // still registered and waits for every token, so no callback outlives the
  // channels and stubs it used.
  class InFlight {
   public:
    // context (may be empty) is cancelled by ~Backends until Unregister; a
    // weak reference, so ~Backends can keep it alive while it cancels
    // without holding its lock (a cancellation may run the callback inline).
    InFlight(Backends* backends, std::weak_ptr<grpc::ClientContext> context);
    ~InFlight();
    InFlight(const InFlight&) = delete;
    InFlight& operator=(const InFlight&) = delete;
    // Before the context is destroyed.
    void Unregister();

   private:
    Backends* backends_;
    bool registered_ = false;
  };
  // True once Quiesce (or ~Backends) has begun: new calls fail at once
  // instead of starting on channels about to go.
  bool shutting_down() const { return shutting_down_.load(std::memory_order_acquire); }
  // Cancels every call still registered and waits until no backend call is
  // in flight; from then on new calls fail at once. Idempotent. The owner
  // of what the callbacks use besides Backends (the orchestrator service's
  // assessor and preference memory) calls it before destroying those.
  void Quiesce();
  ~Backends();

 private:
  Backends() = default;

  std::mutex in_flight_mu_;
  std::condition_variable in_flight_cv_;
  int in_flight_ = 0;
  std::unordered_map<InFlight*, std::weak_ptr<grpc::ClientContext>> contexts_;  // calls ~Backends may cancel
  std::atomic<bool> shutting_down_{false};

  std::array<std::string, kBackendCount> targets_;
  std::shared_ptr<grpc::Channel> gate_channel_, llm_channel_, autoencoder_channel_;
  std::unique_ptr<grace::v1::GateService::Stub> gate_;
  std::unique_ptr<grace::v1::LlmService::Stub> llm_;
  std::unique_ptr<grace::v1::AutoencoderService::Stub> autoencoder_;

  static constexpr int kCodes = 17;
  prometheus::Family<prometheus::Counter>* requests_ = nullptr;
  // Created on first use so /metrics shows only codes that happened.
  std::array<std::array<std::atomic<prometheus::Counter*>, kCodes>, kBackendCount> counters_{};
  std::array<prometheus::Histogram*, kBackendCount> durations_{};
};

}  // namespace grace::services::orchestrator
