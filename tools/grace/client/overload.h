// `grace bench assess --mode overload`: what the orchestrator does at twice
// the load it can serve. It measures the unloaded p99 (one call at a time)
// and the capacity (closed loop at `capacity_concurrency` calls in flight,
// which should not exceed the orchestrator's --max-inflight), then offers
// `factor` x capacity open loop (calls sent on a fixed schedule, whether or
// not earlier ones have come back, as independent robots do). Reported per
// run and as the median: the served calls' p50/p99 against the unloaded
// p99, the share refused (RESOURCE_EXHAUSTED from --max-inflight) and how
// fast a refusal comes.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/core/status.h"
#include "tools/grace/client/load_generator.h"

namespace grace::client {

struct OverloadOptions {
  // target, security, pool, connections, deadline_ms, duration_s, warmup_s
  // and runs; mode and concurrency are set per phase.
  LoadOptions load;
  int capacity_concurrency = 16;
  double factor = 2;
  // An open-loop sender stops sending while this many calls are
  // outstanding (the client's memory bound; counted as not sent).
  int max_outstanding = 20000;
};

struct OverloadRun {
  double offered_per_s = 0;  // calls sent per second
  int64_t sent = 0, served = 0, refused = 0, other_errors = 0, not_sent = 0;
  std::map<std::string, int64_t> error_codes;  // other errors by code
  double served_per_s = 0;
  double served_p50_ms = 0, served_p99_ms = 0, refused_p99_ms = 0;
  double refused_share = 0;  // refused / sent

  nlohmann::json ToJson() const;
};

struct OverloadReport {
  OverloadOptions options;
  double unloaded_p99_ms = 0, unloaded_p50_ms = 0;
  double capacity_per_s = 0;
  std::vector<OverloadRun> runs;
  OverloadRun median;
  // median served p99 / unloaded p99
  double p99_ratio = 0;

  nlohmann::json ToJson() const;
  std::string ToText() const;
};

StatusOr<OverloadReport> RunOverload(const OverloadOptions& options);

}  // namespace grace::client
