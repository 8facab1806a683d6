// The llm service's own Prometheus series (README, Metrics):
//   grace_llm_cache_lookups_total{tier,result}
//   grace_llm_backend_requests_total{backend,code}
//   grace_llm_backend_duration_seconds{backend} (histogram)
//   grace_llm_cache_l2_circuit_open{tier} (1 while L2 is skipped)
//   grace_llm_cache_l2_circuit_changes_total{tier,to}
// Counters for every label value are made up front so the hot path is one
// atomic add. A null registry gives metrics that count nothing.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <string_view>

#include <prometheus/counter.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include "common/core/status.h"

namespace grace::llm {

enum class Tier { kL1 = 0, kSqlite = 1, kRedis = 2, kSingleFlight = 3 };
enum class LookupResult { kHit = 0, kMiss = 1, kError = 2, kCoalesced = 3 };

class LlmMetrics {
 public:
  explicit LlmMetrics(std::shared_ptr<prometheus::Registry> registry, std::string backend = "");

  void Lookup(Tier tier, LookupResult result, double count = 1) {
    if (auto* c = lookups_[static_cast<int>(tier)][static_cast<int>(result)]) c->Increment(count);
  }
  // One backend HTTP request or replay/sim query, by final status code.
  void BackendRequest(StatusCode code, double seconds);
  // The L2 circuit breaker opened (true) or closed.
  void L2Circuit(Tier tier, bool open);

 private:
  std::shared_ptr<prometheus::Registry> registry_;
  std::array<std::array<prometheus::Counter*, 4>, 4> lookups_{};
  std::array<prometheus::Counter*, 16> requests_{};
  prometheus::Histogram* duration_ = nullptr;
  std::array<prometheus::Gauge*, 3> circuit_open_{};
  std::array<std::array<prometheus::Counter*, 2>, 3> circuit_changes_{};  // [tier][to open?]
};

}  // namespace grace::llm
