#include "common/llm/rate_limiter.h"

#include <algorithm>
#include <string>
#include <thread>

namespace grace::llm {

RateLimiter::RateLimiter(double qps, int burst)
    : qps_(qps),
      interval_(qps > 0 ? std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / qps))
                        : Clock::duration::zero()),
      burst_(interval_ * std::max(0, burst - 1)) {}

Status RateLimiter::Acquire(const CallContext& call) {
  if (qps_ <= 0) return Status::Ok();
  Clock::time_point slot;
  {
    std::lock_guard lock(mu_);
    const auto now = Clock::now();
    // Unused slots of a quiet spell are kept only up to the burst.
    slot = std::max(next_, now - burst_);
    if (call.has_deadline() && slot > call.deadline()) {
      return ResourceExhausted("the LLM backend query limit (--llm-qps " + std::to_string(qps_) +
                               ", GRACE_LLM_QPS) has no free slot before the call's deadline");
    }
    next_ = slot + interval_;
  }
  while (Clock::now() < slot) {
    GRACE_RETURN_IF_ERROR(call.Check("while waiting for an --llm-qps slot"));
    std::this_thread::sleep_until(std::min(slot, Clock::now() + kCancelPollInterval));
  }
  return Status::Ok();
}

}  // namespace grace::llm
