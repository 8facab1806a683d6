#include "common/rpc/rate_limiter.h"

#include <gtest/gtest.h>

namespace grace::rpc {
namespace {

using namespace std::chrono_literals;
using Clock = ClientRateLimiter::Clock;

TEST(ClientRateLimiter, OffByDefaultAdmitsEverything) {
  ClientRateLimiter limiter(ClientRateOptions{});
  EXPECT_FALSE(limiter.enabled());
  for (int i = 0; i < 1000; ++i) ASSERT_TRUE(limiter.Take("a", 100).ok());
  EXPECT_EQ(limiter.tracked(), 0u);
}

TEST(ClientRateLimiter, BurstThenRefusalNamingClientAndFlagThenRefill) {
  ClientRateLimiter limiter({.rate = 10, .burst = 5, .max_tracked_clients = 100});
  const auto t0 = Clock::now();
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(limiter.Take("robot-1", 1, t0).ok()) << i;
  const Status refused = limiter.Take("robot-1", 1, t0);
  EXPECT_EQ(refused.code(), StatusCode::kResourceExhausted);
  EXPECT_NE(refused.message().find("robot-1"), std::string::npos) << refused.message();
  EXPECT_NE(refused.message().find("--client-rate"), std::string::npos) << refused.message();
  EXPECT_NE(refused.message().find("--client-burst"), std::string::npos) << refused.message();
  // Another client has its own bucket.
  EXPECT_TRUE(limiter.Take("robot-2", 1, t0).ok());
  // 10 tokens/s: 100 ms gives one token back, not two.
  EXPECT_TRUE(limiter.Take("robot-1", 1, t0 + 100ms).ok());
  EXPECT_FALSE(limiter.Take("robot-1", 1, t0 + 100ms).ok());
  // A long idle spell refills to the burst, never beyond.
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(limiter.Take("robot-1", 1, t0 + 1h).ok()) << i;
  EXPECT_FALSE(limiter.Take("robot-1", 1, t0 + 1h).ok());
}

TEST(ClientRateLimiter, BatchLargerThanBurstIsAdmittedOnAFullBucketAndPaidFor) {
  ClientRateLimiter limiter({.rate = 10, .burst = 5, .max_tracked_clients = 100});
  const auto t0 = Clock::now();
  ASSERT_TRUE(limiter.Take("batch", 20, t0).ok());
  // 20 taken from 5: 15 in debt, so the next scene waits (15 + 1) / 10 s.
  EXPECT_FALSE(limiter.Take("batch", 1, t0 + 1500ms).ok());
  EXPECT_TRUE(limiter.Take("batch", 1, t0 + 1600ms).ok());
}

TEST(ClientRateLimiter, TableIsBoundedAndDropsTheLeastRecentlyUsed) {
  ClientRateLimiter limiter({.rate = 1, .burst = 1, .max_tracked_clients = 3});
  const auto t0 = Clock::now();
  ASSERT_TRUE(limiter.Take("a", 1, t0).ok());
  ASSERT_TRUE(limiter.Take("b", 1, t0).ok());
  ASSERT_TRUE(limiter.Take("c", 1, t0).ok());
  EXPECT_FALSE(limiter.Take("a", 1, t0).ok());  // a is now the most recent
  ASSERT_TRUE(limiter.Take("d", 1, t0).ok());   // drops b
  EXPECT_EQ(limiter.tracked(), 3u);
  EXPECT_FALSE(limiter.Take("a", 1, t0).ok());  // a kept its empty bucket
  EXPECT_FALSE(limiter.Take("c", 1, t0).ok());  // c too
  EXPECT_TRUE(limiter.Take("b", 1, t0).ok());   // b was forgotten: a full bucket again
  for (int i = 0; i < 10000; ++i) (void)limiter.Take("x" + std::to_string(i), 1, t0);
  EXPECT_EQ(limiter.tracked(), 3u);
}

TEST(ClientRateLimiter, DefaultBurstIsOneSecondOfRate) {
  EXPECT_EQ((ClientRateOptions{.rate = 50}.effective_burst()), 50);
  EXPECT_EQ((ClientRateOptions{.rate = 0.5}.effective_burst()), 1);
  EXPECT_EQ((ClientRateOptions{.rate = 50, .burst = 7}.effective_burst()), 7);
}

}  // namespace
}  // namespace grace::rpc
