#include "common/llm/rate_limiter.h"

#include <chrono>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace grace::llm {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

TEST(RateLimiterTest, SpacesQueriesAtTheRate) {
  RateLimiter limiter(50);  // one per 20 ms
  const auto begin = Clock::now();
  for (int i = 0; i < 26; ++i) ASSERT_TRUE(limiter.Acquire(CallContext()).ok());
  const auto took = Clock::now() - begin;
  EXPECT_GE(took, 480ms);
  EXPECT_LT(took, 2s);
}

TEST(RateLimiterTest, NoSlotBeforeTheDeadlineIsRefusedAtOnce) {
  RateLimiter limiter(2);  // one per 500 ms
  ASSERT_TRUE(limiter.Acquire(CallContext()).ok());
  const auto begin = Clock::now();
  const Status s = limiter.Acquire(CallContext::WithTimeout(100ms));
  EXPECT_LT(Clock::now() - begin, 50ms);
  EXPECT_EQ(s.code(), StatusCode::kResourceExhausted);
  EXPECT_THAT(s.message(), ::testing::HasSubstr("--llm-qps"));
  EXPECT_TRUE(RateLimiter(0).Acquire(CallContext()).ok());
}

}  // namespace
}  // namespace grace::llm
