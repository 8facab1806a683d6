#include "common/llm/metrics.h"

namespace grace::llm {

LlmMetrics::LlmMetrics(std::shared_ptr<prometheus::Registry> registry, std::string backend)
    : registry_(std::move(registry)) {
  if (!registry_) return;
  auto& lookups = prometheus::BuildCounter()
                      .Name("grace_llm_cache_lookups_total")
                      .Help("Top-k cache lookups by tier and result")
                      .Register(*registry_);
  const char* tiers[] = {"l1", "sqlite", "redis", "single_flight"};
  const char* results[] = {"hit", "miss", "error", "coalesced"};
  for (int t = 0; t < 4; ++t) {
    for (int r = 0; r < 4; ++r) {
      // Only combinations that can happen, so dashboards show no dead series.
      const bool flight = t == 3;
      if (flight != (r == 3)) continue;
      lookups_[t][r] = &lookups.Add({{"tier", tiers[t]}, {"result", results[r]}});
    }
  }
  auto& circuit = prometheus::BuildGauge()
                      .Name("grace_llm_cache_l2_circuit_open")
                      .Help("1 while the L2 cache tier is skipped after failures (circuit breaker open)")
                      .Register(*registry_);
  auto& changes = prometheus::BuildCounter()
                      .Name("grace_llm_cache_l2_circuit_changes_total")
                      .Help("L2 circuit breaker transitions, by the state entered")
                      .Register(*registry_);
  for (int t = 1; t <= 2; ++t) {
    circuit_open_[t] = &circuit.Add({{"tier", tiers[t]}});
    circuit_changes_[t][1] = &changes.Add({{"tier", tiers[t]}, {"to", "open"}});
    circuit_changes_[t][0] = &changes.Add({{"tier", tiers[t]}, {"to", "closed"}});
  }
  auto& requests = prometheus::BuildCounter()
                       .Name("grace_llm_backend_requests_total")
                       .Help("LLM backend queries by final status code")
                       .Register(*registry_);
  for (int c = 0; c < 16; ++c) {
    std::string name(StatusCodeName(static_cast<StatusCode>(c)));
    requests_[c] = &requests.Add({{"backend", backend}, {"code", name}});
  }
  auto& duration = prometheus::BuildHistogram()
                       .Name("grace_llm_backend_duration_seconds")
                       .Help("Latency of LLM backend queries (including retries)")
                       .Register(*registry_);
  duration_ = &duration.Add({{"backend", backend}},
                            prometheus::Histogram::BucketBoundaries{0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05,
                                                                    0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60});
}

void LlmMetrics::L2Circuit(Tier tier, bool open) {
  const int t = static_cast<int>(tier);
  if (t < 1 || t > 2) return;
  if (circuit_open_[t]) circuit_open_[t]->Set(open ? 1 : 0);
  if (auto* c = circuit_changes_[t][open ? 1 : 0]) c->Increment();
}

void LlmMetrics::BackendRequest(StatusCode code, double seconds) {
  const int c = static_cast<int>(code);
  if (c >= 0 && c < 16 && requests_[c]) requests_[c]->Increment();
  if (duration_) duration_->Observe(seconds);
}

}  // namespace grace::llm
