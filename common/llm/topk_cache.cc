#include "common/llm/topk_cache.h"

#include <chrono>

#include <spdlog/spdlog.h>

namespace grace::llm {
namespace {

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

std::string_view AnswerTierName(AnswerTier tier) {
  switch (tier) {
    case AnswerTier::kL1: return "l1";
    case AnswerTier::kL2Sqlite: return "l2-sqlite";
    case AnswerTier::kL2Redis: return "l2-redis";
    case AnswerTier::kBackend: return "backend";
    case AnswerTier::kUnspecified: break;
  }
  return "unspecified";
}

TopKCache::TopKCache(size_t l1_entries, std::chrono::milliseconds l1_ttl, std::unique_ptr<L2Cache> l2,
                     std::shared_ptr<LlmMetrics> metrics)
    : l1_(l1_entries, l1_ttl), l2_(std::move(l2)), metrics_(metrics ? std::move(metrics)
                                                                    : std::make_shared<LlmMetrics>(nullptr)) {
  if (l2_) {
    const bool redis = l2_->kind() == "redis";
    l2_tier_ = redis ? AnswerTier::kL2Redis : AnswerTier::kL2Sqlite;
    l2_metric_tier_ = redis ? Tier::kRedis : Tier::kSqlite;
  }
}

std::shared_ptr<const TopK> TopKCache::PeekL1(const CacheKey& key) {
  auto v = l1_.GetShared(key);
  if (v) {
    hits_l1_.fetch_add(1, std::memory_order_relaxed);
    metrics_->Lookup(Tier::kL1, LookupResult::kHit);
  }
  return v;
}

void TopKCache::CountL1Hits(int64_t hits) {
  if (hits <= 0) return;
  hits_l1_.fetch_add(hits, std::memory_order_relaxed);
  metrics_->Lookup(Tier::kL1, LookupResult::kHit, static_cast<double>(hits));
}

StatusOr<CachedAnswer> TopKCache::GetOrCompute(const CacheSubject& subject, const CacheKey& key,
                                               const std::function<StatusOr<TopK>()>& compute) {
  if (auto v = PeekL1(key)) return CachedAnswer{std::move(v), AnswerTier::kL1};
  metrics_->Lookup(Tier::kL1, LookupResult::kMiss);

  std::promise<StatusOr<CachedAnswer>> promise;
  {
    std::unique_lock lock(flights_mu_);
    auto it = flights_.find(key);
    if (it != flights_.end()) {
      Flight flight = it->second;
      lock.unlock();
      coalesced_.fetch_add(1, std::memory_order_relaxed);
      metrics_->Lookup(Tier::kSingleFlight, LookupResult::kCoalesced);
      return flight.get();
    }
    flights_.emplace(key, promise.get_future().share());
  }
  StatusOr<CachedAnswer> result = Lead(subject, key, compute);
  promise.set_value(result);
  std::lock_guard lock(flights_mu_);
  flights_.erase(key);
  return result;
}

StatusOr<CachedAnswer> TopKCache::Lead(const CacheSubject& subject, const CacheKey& key,
                                       const std::function<StatusOr<TopK>()>& compute) {
  // A leader that finished between our L1 miss and registering the flight
  // has already filled L1.
  if (auto v = l1_.GetShared(key)) {
    hits_l1_.fetch_add(1, std::memory_order_relaxed);
    return CachedAnswer{std::move(v), AnswerTier::kL1};
  }
  if (l2_) {
    auto got = l2_->Get(key);
    if (!got.ok()) {
      metrics_->Lookup(l2_metric_tier_, LookupResult::kError);
      spdlog::warn("top-k cache: {} read failed, asking the backend: {}", l2_->kind(), got.status().ToString());
    } else if (got->has_value()) {
      metrics_->Lookup(l2_metric_tier_, LookupResult::kHit);
      hits_l2_.fetch_add(1, std::memory_order_relaxed);
      auto value = std::make_shared<const TopK>(std::move(**got));
      l1_.Put(key, value);
      return CachedAnswer{std::move(value), l2_tier_};
    } else {
      metrics_->Lookup(l2_metric_tier_, LookupResult::kMiss);
    }
  }
  misses_.fetch_add(1, std::memory_order_relaxed);
  StatusOr<TopK> computed = compute();
  if (!computed.ok()) return computed.status();  // never cached
  auto value = std::make_shared<const TopK>(std::move(*computed));
  l1_.Put(key, value);
  if (l2_) {
    CacheRecord record{std::string(subject.model_id), std::string(subject.template_key), subject.k,
                       std::string(subject.prompt), *value, NowUnixMs()};
    Status put = l2_->Put(key, record);
    if (!put.ok()) spdlog::warn("top-k cache: {} write failed: {}", l2_->kind(), put.ToString());
  }
  return CachedAnswer{std::move(value), AnswerTier::kBackend};
}

Status TopKCache::Put(const CacheRecord& record) {
  const CacheKey key = record.Key();
  l1_.Put(key, record.topk);
  if (l2_) return l2_->Put(key, record);
  return Status::Ok();
}

CacheCounters TopKCache::Counters() {
  CacheCounters c;
  c.l1_entries = static_cast<int64_t>(l1_.size());
  c.l1_capacity = static_cast<int64_t>(l1_.capacity());
  if (l2_) {
    c.l2_kind = std::string(l2_->kind());
    c.l2_location = l2_->location();
    auto n = l2_->Count();
    c.l2_entries = n.ok() ? *n : -1;
  }
  c.hits_l1 = hits_l1_.load();
  c.hits_l2 = hits_l2_.load();
  c.misses = misses_.load();
  c.coalesced = coalesced_.load();
  return c;
}

}  // namespace grace::llm
