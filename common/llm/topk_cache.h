// The tiered top-k cache: L1 (in-process LRU) in front of an optional L2
// (SQLite or Redis), with single flight: concurrent misses on one key make
// exactly one backend call and share its answer. Failed answers are never
// stored. An L2 that fails is skipped for a while (a circuit breaker), so a
// dead Redis costs no connect timeout per miss. A waiter waits at most until
// its own call's deadline; when the
// call that asked gave up (its deadline passed or it was cancelled), the
// waiters still in time ask again instead of sharing that failure.
#pragma once

#include <atomic>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>

#include "common/core/status.h"
#include "common/llm/cache_key.h"
#include "common/llm/call_context.h"
#include "common/llm/circuit_breaker.h"
#include "common/llm/l1_cache.h"
#include "common/llm/l2_cache.h"
#include "common/llm/metrics.h"
#include "common/llm/topk.h"

namespace grace::llm {

// Which tier answered; numbers equal grace.v1.CacheTier.
enum class AnswerTier { kUnspecified = 0, kL1 = 1, kL2Sqlite = 2, kL2Redis = 3, kBackend = 4 };
std::string_view AnswerTierName(AnswerTier tier);

struct CachedAnswer {
  std::shared_ptr<const TopK> topk;
  AnswerTier tier = AnswerTier::kUnspecified;
};

// What a lookup is about: the key's parts, stored with the entry in L2.
struct CacheSubject {
  std::string_view model_id;
  std::string_view template_key;
  std::string_view prompt;
  int k = 5;
  CacheKey Key() const { return MakeCacheKey(model_id, template_key, prompt, k); }
};

struct CacheCounters {
  int64_t l1_entries = 0;
  int64_t l1_capacity = 0;
  std::string l2_kind = "none";
  std::string l2_location;
  int64_t l2_entries = 0;
  int64_t hits_l1 = 0;
  int64_t hits_l2 = 0;
  int64_t misses = 0;
  int64_t coalesced = 0;
};

class TopKCache {
 public:
  TopKCache(size_t l1_entries, std::chrono::milliseconds l1_ttl, std::unique_ptr<L2Cache> l2,
            std::shared_ptr<LlmMetrics> metrics = nullptr);

  // The L1 fast path alone (no locks beyond one shard's).
  std::shared_ptr<const TopK> PeekL1(const CacheKey& key);
  // The same, leaving the hit to be counted with CountL1Hits: a batch counts
  // its hits once instead of once per action (each count is an atomic
  // update that every Score thread shares).
  std::shared_ptr<const TopK> PeekL1Uncounted(const CacheKey& key) { return l1_.GetShared(key); }
  void CountL1Hits(int64_t hits);

  // L1, then L2, then compute() once per key however many callers wait.
  // compute() works for `call` (it is the leader's call).
  StatusOr<CachedAnswer> GetOrCompute(const CacheSubject& subject, const CacheKey& key,
                                      const std::function<StatusOr<TopK>()>& compute, const CallContext& call = {});

  // Stores a record in L2 (and L1): cache import.
  Status Put(const CacheRecord& record);

  CacheCounters Counters();
  L2Cache* l2() { return l2_.get(); }
  // Whether L2 is being skipped after failures (circuit_breaker.h).
  bool l2_circuit_open() const { return breaker_.open(); }

 private:
  struct FlightResult {
    StatusOr<CachedAnswer> answer;
    bool leader_gave_up = false;  // failed because the leader's call ended
  };
  using Flight = std::shared_future<FlightResult>;
  StatusOr<CachedAnswer> Lead(const CacheSubject& subject, const CacheKey& key,
                              const std::function<StatusOr<TopK>()>& compute);
  // Waits for flight to finish, at most until call's deadline.
  static Status Await(const Flight& flight, const CallContext& call);

  L1Cache l1_;
  std::unique_ptr<L2Cache> l2_;
  std::shared_ptr<LlmMetrics> metrics_;
  AnswerTier l2_tier_ = AnswerTier::kUnspecified;
  Tier l2_metric_tier_ = Tier::kSqlite;
  CircuitBreaker breaker_;
  std::mutex flights_mu_;
  std::unordered_map<CacheKey, Flight, CacheKeyHash> flights_;
  std::atomic<int64_t> hits_l1_{0}, hits_l2_{0}, misses_{0}, coalesced_{0};
};

}  // namespace grace::llm
