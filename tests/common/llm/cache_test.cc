#include <cmath>
#include <filesystem>
#include <thread>

#include <sqlite3.h>

#include <atomic>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/llm/cache_key.h"
#include "common/llm/l1_cache.h"
#include "common/llm/l2_cache.h"
#include "common/llm/topk_cache.h"

namespace grace::llm {
namespace {

TopK Answer(double a) { return TopKFromProbabilities({a, 1 - a, 0, 0, 0}); }

CacheKey Key(int i) { return MakeCacheKey("m", "t@1", "prompt " + std::to_string(i), 5); }

TEST(CacheKeyTest, EveryPartChangesTheKey) {
  const CacheKey k = MakeCacheKey("m", "t@1", "p", 5);
  EXPECT_EQ(k, MakeCacheKey("m", "t@1", "p", 5));
  EXPECT_NE(k, MakeCacheKey("m2", "t@1", "p", 5));
  EXPECT_NE(k, MakeCacheKey("m", "t@2", "p", 5));
  EXPECT_NE(k, MakeCacheKey("m", "t@1", "p ", 5));
  EXPECT_NE(k, MakeCacheKey("m", "t@1", "p", 3));
  // Length prefixes: moving bytes between parts is a different key.
  EXPECT_NE(MakeCacheKey("ab", "c", "p", 5), MakeCacheKey("a", "bc", "p", 5));
  CacheKey back;
  ASSERT_TRUE(CacheKey::FromHex(k.Hex(), &back));
  EXPECT_EQ(back, k);
  EXPECT_EQ(k.Hex().size(), 32u);
  EXPECT_FALSE(CacheKey::FromHex("xyz", &back));
}

TEST(L1CacheTest, EvictsLeastRecentlyUsedWithinTheBound) {
  L1Cache cache(3, std::chrono::milliseconds(0), 1);
  for (int i = 0; i < 3; ++i) cache.Put(Key(i), Answer(0.1 * i));
  ASSERT_TRUE(cache.Get(Key(0)));  // 0 is now the most recent
  cache.Put(Key(3), Answer(0.3));
  EXPECT_EQ(cache.size(), 3u);
  EXPECT_TRUE(cache.Get(Key(0)));
  EXPECT_FALSE(cache.Get(Key(1)));  // the least recently used went
  EXPECT_TRUE(cache.Get(Key(3)));
  // Sharded: the total never exceeds the capacity.
  L1Cache big(1000);
  for (int i = 0; i < 5000; ++i) big.Put(Key(i), Answer(0.5));
  EXPECT_LE(big.size(), 1000u);
  EXPECT_GE(big.size(), 900u);
  L1Cache off(0);
  off.Put(Key(1), Answer(0.5));
  EXPECT_FALSE(off.Get(Key(1)));
}

TEST(L1CacheTest, EntriesExpireAfterTheTtl) {
  L1Cache cache(10, std::chrono::milliseconds(50));
  cache.Put(Key(1), Answer(0.5));
  EXPECT_TRUE(cache.Get(Key(1)));
  std::this_thread::sleep_for(std::chrono::milliseconds(80));
  EXPECT_FALSE(cache.Get(Key(1)));
  EXPECT_EQ(cache.size(), 0u);
}

std::string TempDb(const std::string& name) {
  const auto p = std::filesystem::path(::testing::TempDir()) / ("grace_cache_" + std::to_string(getpid()) + name);
  std::filesystem::remove(p);
  return p.string();
}

TEST(SqliteCacheTest, StoresRecordsAndIteratesThem) {
  const std::string path = TempDb("a.sqlite");
  auto l2 = OpenL2Cache("sqlite:" + path);
  ASSERT_TRUE(l2.ok()) << l2.status().ToString();
  CacheRecord r{"model", "zhang-davinci@1", 5, "the prompt", Answer(0.25), 1234};
  r.topk.answer = "A";
  ASSERT_TRUE((*l2)->Put(r.Key(), r).ok());
  auto got = (*l2)->Get(r.Key());
  ASSERT_TRUE(got.ok());
  ASSERT_TRUE(got->has_value());
  EXPECT_EQ(got->value().answer, "A");
  ASSERT_EQ(got->value().tokens.size(), 2u);  // letters with p = 0 are not stored
  EXPECT_DOUBLE_EQ(got->value().tokens[0].logprob, std::log(0.25));
  auto miss = (*l2)->Get(Key(77));
  ASSERT_TRUE(miss.ok());
  EXPECT_FALSE(miss->has_value());
  EXPECT_EQ(*(*l2)->Count(), 1);
  std::vector<CacheRecord> all;
  ASSERT_TRUE((*l2)->ForEach([&](const CacheRecord& x) {
                 all.push_back(x);
                 return Status::Ok();
               }).ok());
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].prompt, "the prompt");
  EXPECT_EQ(all[0].created_unix_ms, 1234);
  // Export form round trip, with the key checked against the fields.
  auto back = ParseRecord(SerializeRecord(all[0]), "line 1");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->Key(), r.Key());
  std::string tampered = SerializeRecord(all[0]);
  tampered.replace(tampered.find("the prompt"), 10, "other text");
  EXPECT_EQ(ParseRecord(tampered, "line 2").status().code(), StatusCode::kDataLoss);
}

TEST(SqliteCacheTest, BadSpecsAndUnreachableRedisAreClear) {
  EXPECT_EQ(OpenL2Cache("memcached://x").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(OpenL2Cache("sqlite:").status().code(), StatusCode::kInvalidArgument);
  auto none = OpenL2Cache("none");
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->get(), nullptr);
  auto redis = OpenL2Cache("redis://127.0.0.1:1");
  ASSERT_FALSE(redis.ok());
  EXPECT_EQ(redis.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(redis.status().message(), ::testing::HasSubstr("127.0.0.1:1"));
}

TEST(TopKCacheTest, FailuresAreNotCachedAndL2FillsL1) {
  const std::string path = TempDb("b.sqlite");
  auto l2 = OpenL2Cache("sqlite:" + path);
  ASSERT_TRUE(l2.ok());
  TopKCache cache(100, std::chrono::milliseconds(0), std::move(*l2));
  CacheSubject subject{"m", "t@1", "p", 5};
  const CacheKey key = subject.Key();
  int calls = 0;
  auto fail = [&]() -> StatusOr<TopK> {
    ++calls;
    return Unavailable("down");
  };
  EXPECT_EQ(cache.GetOrCompute(subject, key, fail).status().code(), StatusCode::kUnavailable);
  EXPECT_EQ(cache.GetOrCompute(subject, key, fail).status().code(), StatusCode::kUnavailable);
  EXPECT_EQ(calls, 2);
  auto ok = [&]() -> StatusOr<TopK> {
    ++calls;
    return Answer(0.75);
  };
  auto a = cache.GetOrCompute(subject, key, ok);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->tier, AnswerTier::kBackend);
  EXPECT_EQ(cache.GetOrCompute(subject, key, ok)->tier, AnswerTier::kL1);
  EXPECT_EQ(calls, 3);
  // A second process on the same file: L2 answers, then L1.
  auto reopened = OpenL2Cache("sqlite:" + path);
  ASSERT_TRUE(reopened.ok());
  TopKCache other(100, std::chrono::milliseconds(0), std::move(*reopened));
  EXPECT_EQ(other.GetOrCompute(subject, key, ok)->tier, AnswerTier::kL2Sqlite);
  EXPECT_EQ(other.GetOrCompute(subject, key, ok)->tier, AnswerTier::kL1);
  EXPECT_EQ(calls, 3);
  const auto c = other.Counters();
  EXPECT_EQ(c.hits_l2, 1);
  EXPECT_EQ(c.hits_l1, 1);
  EXPECT_EQ(c.l2_entries, 1);
}

TEST(TopKCacheTest, ConcurrentMissesShareOneCall) {
  TopKCache cache(100, std::chrono::milliseconds(0), nullptr);
  CacheSubject subject{"m", "t@1", "p", 5};
  const CacheKey key = subject.Key();
  std::atomic<int> calls{0};
  auto slow = [&]() -> StatusOr<TopK> {
    ++calls;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    return Answer(0.5);
  };
  std::vector<std::thread> threads;
  for (int i = 0; i < 100; ++i) {
    threads.emplace_back([&] { EXPECT_TRUE(cache.GetOrCompute(subject, key, slow).ok()); });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(calls.load(), 1);
  const auto c = cache.Counters();
  EXPECT_EQ(c.misses, 1);
  EXPECT_EQ(c.coalesced + c.hits_l1, 99);
}

// A leader whose backend attempt times out a few ms before its own deadline
// (curl's timer, set from the time left, fired at 245 of 250 ms) ran out of
// time all the same: a waiter with time left asks again instead of being
// handed that timeout (LlmServiceTest.WaitersAskAgainWhenTheAskingCallGivesUp
// failed now and then this way).
TEST(TopKCacheTest, LeaderTimingOutJustBeforeItsDeadlineLetsWaitersAskAgain) {
  TopKCache cache(100, std::chrono::milliseconds(0), nullptr);
  CacheSubject subject{"m", "t@1", "p", 5};
  const CacheKey key = subject.Key();
  const auto leader_call = CallContext::WithTimeout(std::chrono::milliseconds(400));
  auto times_out_early = [&]() -> StatusOr<TopK> {
    while (cache.Counters().coalesced == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    std::this_thread::sleep_until(leader_call.deadline() - std::chrono::milliseconds(8));
    return DeadlineExceeded("backend POST timed out at the call's deadline");
  };
  std::atomic<int> waiter_asked{0};
  auto answers = [&]() -> StatusOr<TopK> {
    ++waiter_asked;
    return Answer(0.75);
  };
  StatusOr<CachedAnswer> leader = Internal("unset"), waiter = Internal("unset");
  std::thread lead([&] { leader = cache.GetOrCompute(subject, key, times_out_early, leader_call); });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::thread wait([&] {
    waiter = cache.GetOrCompute(subject, key, answers, CallContext::WithTimeout(std::chrono::seconds(10)));
  });
  lead.join();
  wait.join();
  EXPECT_EQ(leader.status().code(), StatusCode::kDeadlineExceeded);
  ASSERT_TRUE(waiter.ok()) << waiter.status().message();
  EXPECT_EQ(waiter->tier, AnswerTier::kBackend);
  EXPECT_EQ(waiter_asked.load(), 1);
}

// A backend call that throws must not break the key: the leader and its
// waiters get an error, and the next caller asks again (before, the waiters
// got a broken promise and every later call joined the dead flight).
TEST(TopKCacheTest, ThrowingBackendCallLeavesNoBrokenFlight) {
  TopKCache cache(100, std::chrono::milliseconds(0), nullptr);
  CacheSubject subject{"m", "t@1", "p", 5};
  const CacheKey key = subject.Key();
  std::atomic<bool> entered{false};
  auto throws = [&]() -> StatusOr<TopK> {
    entered = true;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    throw std::runtime_error("backend exploded");
  };
  StatusOr<CachedAnswer> leader = Internal("unset"), waiter = Internal("unset");
  std::thread lead([&] {
    EXPECT_NO_THROW(leader = cache.GetOrCompute(subject, key, throws));
  });
  while (!entered) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  std::thread wait([&] {
    EXPECT_NO_THROW(waiter = cache.GetOrCompute(subject, key, throws));
  });
  lead.join();
  wait.join();
  ASSERT_FALSE(leader.ok());
  EXPECT_EQ(leader.status().code(), StatusCode::kInternal);
  EXPECT_THAT(leader.status().message(), ::testing::HasSubstr("backend exploded"));
  EXPECT_FALSE(waiter.ok());
  auto ok = [&]() -> StatusOr<TopK> { return Answer(0.25); };
  StatusOr<CachedAnswer> again = Internal("unset");
  EXPECT_NO_THROW(again = cache.GetOrCompute(subject, key, ok));
  ASSERT_TRUE(again.ok()) << again.status().message();
  EXPECT_EQ(again->tier, AnswerTier::kBackend);
}

// An answer that cannot be a probability (logprob 750: exp overflows; NaN)
// is refused and never cached, in L1 or L2.
TEST(TopKCacheTest, NonProbabilityAnswersAreRefusedNotCached) {
  const std::string path = TempDb("nonprob.sqlite");
  auto l2 = OpenL2Cache("sqlite:" + path);
  ASSERT_TRUE(l2.ok());
  TopKCache cache(100, std::chrono::milliseconds(0), std::move(*l2));
  for (double bad : {750.0, std::nan("")}) {
    // The subject holds views: the prompt must outlive it (a temporary here
    // was a stack-use-after-scope that ASan found).
    const std::string prompt = "p" + std::to_string(bad);
    CacheSubject subject{"m", "t@1", prompt, 5};
    const CacheKey key = subject.Key();
    int calls = 0;
    auto compute = [&]() -> StatusOr<TopK> {
      ++calls;
      TopK t;
      t.tokens.push_back({"A", bad});
      return t;
    };
    auto first = cache.GetOrCompute(subject, key, compute);
    ASSERT_FALSE(first.ok()) << bad;
    EXPECT_EQ(first.status().code(), StatusCode::kFailedPrecondition);
    EXPECT_THAT(first.status().message(), ::testing::HasSubstr("not the log of a probability"));
    EXPECT_FALSE(cache.GetOrCompute(subject, key, compute).ok());
    EXPECT_EQ(calls, 2) << "a refused answer was cached";
  }
  EXPECT_EQ(cache.Counters().l2_entries, 0);
  EXPECT_FALSE(ParseTopK(R"({"top": [["A", 750]]})", "x").ok());
}

// Another process (here: another connection, which SQLite locks the same
// way) holds the file's write lock: lookups are still answered, quickly,
// instead of each waiting 5 s behind one mutex.
TEST(TopKCacheTest, SqliteLockedElsewhereDoesNotStallCalls) {
  const std::string path = TempDb("locked.sqlite");
  auto l2 = OpenL2Cache("sqlite:" + path);
  ASSERT_TRUE(l2.ok());
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &other), SQLITE_OK);
  // The write lock (in WAL mode readers still read; every write waits).
  ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE; INSERT INTO grace_meta VALUES('lock','held');",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  TopKCache cache(0, std::chrono::milliseconds(0), std::move(*l2));
  auto compute = [&]() -> StatusOr<TopK> { return Answer(0.5); };
  std::vector<std::thread> threads;
  std::atomic<int> failed{0};
  std::atomic<int64_t> worst_ms{0};
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < 25; ++i) {
        const std::string prompt = "locked " + std::to_string(t * 100 + i);  // outlives the views
        CacheSubject subject{"m", "t@1", prompt, 5};
        const auto begin = std::chrono::steady_clock::now();
        if (!cache.GetOrCompute(subject, subject.Key(), compute).ok()) ++failed;
        const int64_t ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                               std::chrono::steady_clock::now() - begin).count();
        int64_t prev = worst_ms.load();
        while (ms > prev && !worst_ms.compare_exchange_weak(prev, ms)) {
        }
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(failed, 0);
  EXPECT_LT(worst_ms.load(), 1000) << "a lookup waited " << worst_ms.load() << " ms for the locked file";
  EXPECT_TRUE(cache.l2_circuit_open());
  sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr);
  sqlite3_close(other);
}

}  // namespace
}  // namespace grace::llm
