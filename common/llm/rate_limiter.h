// A global limit on backend queries per second (--llm-qps), so a paid
// model's bill per hour is bounded whatever the traffic: each query takes
// the next slot 1/qps after the previous one; a query whose slot would come
// after its call's deadline is refused at once (RESOURCE_EXHAUSTED naming
// the flag) instead of waiting in vain.
#pragma once

#include <chrono>
#include <mutex>

#include "common/core/status.h"
#include "common/llm/call_context.h"

namespace grace::llm {

class RateLimiter {
 public:
  // qps <= 0: no limit. burst: queries that may go at once after a quiet spell.
  explicit RateLimiter(double qps, int burst = 1);
  Status Acquire(const CallContext& call);
  double qps() const { return qps_; }

 private:
  using Clock = std::chrono::steady_clock;
  const double qps_;
  const Clock::duration interval_;
  const Clock::duration burst_;
  std::mutex mu_;
  Clock::time_point next_{};
};

}  // namespace grace::llm
