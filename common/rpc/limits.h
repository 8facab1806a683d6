// The limits every service enforces on what one call, one connection and the
// whole process may take, each a flag with a GRACE_* environment fallback
// (README "Reliability"). Message size and streams per connection are set on
// the gRPC server; calls in flight and items per call are checked by the
// adapters with the helpers here, so each refusal names its limit and flag.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>

#include "common/core/status.h"

namespace grace::rpc {

struct ServerLimits {
  // gRPC's own default; a batch client splits larger inputs.
  int max_receive_bytes = 4 << 20;
  // HTTP/2 streams one connection may have open at once.
  int max_concurrent_streams = 256;
  // Calls being handled at once; beyond, RESOURCE_EXHAUSTED at once (0 = no limit).
  int max_inflight = 2048;
  // Scenes / items in one batched call (AssessBatch, Classify, Score, Correct,
  // Explain, Whatif).
  int max_batch_items = 10000;
};

// --max-receive-bytes, --max-concurrent-streams, --max-inflight,
// --max-batch-items (GRACE_MAX_RECEIVE_BYTES, ...).
void AddLimitFlags(CLI::App& app, ServerLimits& limits);

// Message size and streams per connection on the builder.
void ApplyLimits(grpc::ServerBuilder& builder, const ServerLimits& limits);

// INVALID_ARGUMENT when a call carries more than max items:
// "<field> has N items; at most M per call (--max-batch-items, GRACE_MAX_BATCH_ITEMS)".
Status CheckBatchItems(int items, int max, std::string_view field);

// How every refusal during a drain begins (server.cc logs those as
// refusals, not as faults: one warning per refused call flooded the log of
// every SIGTERM under load).
inline constexpr std::string_view kDrainRefusalPrefix = "shutting down (SIGTERM)";

// Counts the calls a service is handling; a call that would exceed the limit
// is refused at once rather than queued (a queue that grows under overload
// only turns every answer late).
class InflightLimiter {
 public:
  explicit InflightLimiter(int max) : max_(max) {}
  // Held while a call is in flight; null when the limit is reached.
  using Token = std::shared_ptr<void>;
  Token TryAcquire();
  // RESOURCE_EXHAUSTED naming --max-inflight and its value; UNAVAILABLE
  // once draining.
  grpc::Status Refusal() const;
  int in_flight() const { return in_flight_.load(std::memory_order_relaxed); }
  int max() const { return max_; }

  // SIGTERM: every call from now on is refused with UNAVAILABLE (not
  // started; the client may retry another replica) while the server still
  // accepts and matches calls. gRPC's Shutdown cancels the calls that have
  // arrived but are not yet matched to a handler, and under load there are
  // always some (the callback server keeps one request posted per method):
  // they ended CANCELLED. Refusing first, and shutting down once no call has
  // come for a while, leaves none of them.
  void StartDraining() { draining_.store(true, std::memory_order_release); }
  bool draining() const { return draining_.load(std::memory_order_acquire); }
  // Waits until no call holds a token and none has arrived for `quiet`, or
  // until `deadline`; true when quiet.
  bool WaitQuiet(std::chrono::milliseconds quiet, std::chrono::steady_clock::time_point deadline) const;

 private:
  const int max_;
  std::atomic<int> in_flight_{0};
  std::atomic<bool> draining_{false};
  // steady_clock nanoseconds of the last TryAcquire.
  std::atomic<int64_t> last_arrival_ns_{0};
};

// What an adapter enforces per call: set from the server's limits
// (Server::call_limits()); the default admits everything.
struct CallLimits {
  InflightLimiter* inflight = nullptr;
  int max_batch_items = 1 << 30;
  // OK with *token holding the call's slot, or the refusal: INVALID_ARGUMENT
  // for more than max_batch_items in `field`, RESOURCE_EXHAUSTED beyond
  // --max-inflight.
  grpc::Status Admit(int items, std::string_view field, InflightLimiter::Token* token) const;
};

}  // namespace grace::rpc
