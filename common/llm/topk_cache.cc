#include "common/llm/topk_cache.h"

#include <chrono>
#include <exception>
#include <optional>
#include <string>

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
    // One log line and one metric change per transition, never per lookup.
    breaker_.set_on_change([this](bool open) {
      metrics_->L2Circuit(l2_metric_tier_, open);
      if (open) {
        spdlog::warn("top-k cache: L2 {} ({}) failed; skipping it and asking the backend until a probe succeeds",
                     l2_->kind(), l2_->location());
      } else {
        spdlog::info("top-k cache: L2 {} ({}) answers again", l2_->kind(), l2_->location());
      }
    });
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
                                               const std::function<StatusOr<TopK>()>& compute,
                                               const CallContext& call) {
  if (auto v = PeekL1(key)) return CachedAnswer{std::move(v), AnswerTier::kL1};
  metrics_->Lookup(Tier::kL1, LookupResult::kMiss);
  bool counted = false;
  for (;;) {
    std::promise<FlightResult> promise;
    std::optional<Flight> joined;
    {
      std::lock_guard lock(flights_mu_);
      auto it = flights_.find(key);
      if (it != flights_.end()) {
        joined = it->second;
      } else {
        flights_.emplace(key, promise.get_future().share());
      }
    }
    if (joined) {
      if (!counted) {
        counted = true;
        coalesced_.fetch_add(1, std::memory_order_relaxed);
        metrics_->Lookup(Tier::kSingleFlight, LookupResult::kCoalesced);
      }
      GRACE_RETURN_IF_ERROR(Await(*joined, call));
      const FlightResult& flight = joined->get();
      // The leader's call ended before it had an answer: ask again (lead,
      // or join a newer flight), since this call still has time.
      if (flight.leader_gave_up) continue;
      return flight.answer;
    }
    // Whatever Lead does, the flight is erased and its waiters answered: an
    // exception escaping here would leave them a broken promise and the key
    // joined forever by every later caller.
    StatusOr<CachedAnswer> result = [&]() -> StatusOr<CachedAnswer> {
      try {
        return Lead(subject, key, compute);
      } catch (const std::exception& e) {
        return Internal(std::string("top-k lookup failed with an exception: ") + e.what());
      } catch (...) {
        return Internal("top-k lookup failed with an unknown exception");
      }
    }();
    {
      // Erased before the waiters wake, so that one asking again does not
      // find this flight. A new caller finds the answer in L1 (Lead put it
      // there) or, after a failure, asks again as it would have anyway.
      std::lock_guard lock(flights_mu_);
      flights_.erase(key);
    }
    promise.set_value({result, !result.ok() && call.OutOfTime()});
    return result;
  }
}

Status TopKCache::Await(const Flight& flight, const CallContext& call) {
  if (!call.bounded()) {
    flight.wait();
    return Status::Ok();
  }
  // In slices, to see a cancellation; never past the call's deadline.
  while (flight.wait_for(call.Bound(kCancelPollInterval)) != std::future_status::ready) {
    GRACE_RETURN_IF_ERROR(call.Check("while waiting for the same question asked by another call (single flight)"));
  }
  return Status::Ok();
}

StatusOr<CachedAnswer> TopKCache::Lead(const CacheSubject& subject, const CacheKey& key,
                                       const std::function<StatusOr<TopK>()>& compute) {
  // A leader that finished between our L1 miss and registering the flight
  // has already filled L1.
  if (auto v = l1_.GetShared(key)) {
    hits_l1_.fetch_add(1, std::memory_order_relaxed);
    return CachedAnswer{std::move(v), AnswerTier::kL1};
  }
  const bool use_l2 = l2_ && breaker_.Allow();
  if (use_l2) {
    auto got = l2_->Get(key);
    if (!got.ok()) {
      metrics_->Lookup(l2_metric_tier_, LookupResult::kError);
      spdlog::debug("top-k cache: {} read failed, asking the backend: {}", l2_->kind(), got.status().ToString());
      breaker_.Failure();
    } else if (got->has_value()) {
      breaker_.Success();
      metrics_->Lookup(l2_metric_tier_, LookupResult::kHit);
      hits_l2_.fetch_add(1, std::memory_order_relaxed);
      auto value = std::make_shared<const TopK>(std::move(**got));
      l1_.Put(key, value);
      return CachedAnswer{std::move(value), l2_tier_};
    } else {
      breaker_.Success();
      metrics_->Lookup(l2_metric_tier_, LookupResult::kMiss);
    }
  }
  misses_.fetch_add(1, std::memory_order_relaxed);
  GRACE_ASSIGN_OR_RETURN(TopK computed, compute());  // a failure is never cached
  GRACE_RETURN_IF_ERROR(CheckProbabilities(computed, "backend answer"));  // nor a non-probability
  auto value = std::make_shared<const TopK>(std::move(computed));
  l1_.Put(key, value);
  if (l2_ && breaker_.Allow()) {
    CacheRecord record{std::string(subject.model_id), std::string(subject.template_key), subject.k,
                       std::string(subject.prompt), *value, NowUnixMs()};
    Status put = l2_->Put(key, record);
    if (put.ok()) {
      breaker_.Success();
    } else {
      spdlog::debug("top-k cache: {} write failed: {}", l2_->kind(), put.ToString());
      breaker_.Failure();
    }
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
