// Per-client rate limits (README "Reliability"): one token bucket per caller
// identity, so one robot fleet's retry storm cannot take the capacity every
// other client shares. --max-inflight bounds the process; this bounds each
// client's share of it. The table of buckets is bounded (least recently
// used dropped), so a client that rotates identities costs memory once per
// identity up to the bound and no more. No gRPC here: the caller names the
// client (ClientKey in the orchestrator's adapter).
#pragma once

#include <chrono>
#include <cstdint>
#include <list>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>

#include <CLI/CLI.hpp>

#include "common/core/status.h"

namespace grace::rpc {

struct ClientRateOptions {
  // Tokens (scenes) per second per client; 0 = no per-client limit.
  double rate = 0;
  // Bucket size: how many scenes a client may send at once after an idle
  // spell; 0 = max(1, rate) (one second's worth).
  double burst = 0;
  // Buckets kept; beyond, the least recently used client's is dropped (it
  // starts again with a full bucket, which only errs towards admitting).
  int max_tracked_clients = 10000;

  double effective_burst() const { return burst > 0 ? burst : (rate > 1 ? rate : 1); }
};

// --client-rate, --client-burst, --max-tracked-clients (GRACE_CLIENT_RATE, ...).
void AddClientRateFlags(CLI::App& app, ClientRateOptions& options);

class ClientRateLimiter {
 public:
  using Clock = std::chrono::steady_clock;
  explicit ClientRateLimiter(ClientRateOptions options);

  bool enabled() const { return options_.rate > 0; }
  const ClientRateOptions& options() const { return options_; }

  // Takes `cost` tokens (scenes) from the client's bucket: OK, or
  // RESOURCE_EXHAUSTED naming the client, the rate and the flags. A call is
  // admitted when the bucket holds min(cost, burst) tokens and then takes its
  // full cost (the bucket may go below zero), so a batch larger than the
  // burst is possible and still paid for: the client's long-run rate stays
  // at most --client-rate.
  Status Take(std::string_view client, double cost, Clock::time_point now = Clock::now());

  // Buckets held now (at most max_tracked_clients).
  size_t tracked() const;

 private:
  struct Bucket {
    double tokens;
    Clock::time_point refilled;
    std::list<std::string>::iterator lru;  // position in lru_
  };

  const ClientRateOptions options_;
  mutable std::mutex mu_;
  std::unordered_map<std::string, Bucket> buckets_;
  std::list<std::string> lru_;  // most recently used first
};

}  // namespace grace::rpc
