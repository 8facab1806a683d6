// What the library knows about the call it works for, without gRPC: the
// caller's deadline and whether the caller has gone away. grace-llm's gRPC
// adapter fills it from the ServerContext (deadline) and the reactor's
// OnCancel (cancelled); the scorer carries it to the cache's single flight
// and to every HTTP attempt, so that work for a call nobody waits for stops.
// A default CallContext has no deadline and is never cancelled
// (benchmarks, tools, tests).
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <string_view>

#include "common/core/status.h"

namespace grace::llm {

// How often blocking work for a call (an HTTP transfer, a single-flight
// wait, a retry backoff) looks at its cancelled flag: the most a cancelled
// call keeps that work going.
inline constexpr std::chrono::milliseconds kCancelPollInterval{20};

class CallContext {
 public:
  using Clock = std::chrono::steady_clock;

  CallContext() = default;
  // cancelled: set by the owner when the caller goes away; may be null.
  CallContext(Clock::time_point deadline, std::shared_ptr<const std::atomic<bool>> cancelled)
      : deadline_(deadline), cancelled_(std::move(cancelled)) {}
  static CallContext WithTimeout(std::chrono::milliseconds timeout) {
    return CallContext(Clock::now() + timeout, nullptr);
  }

  bool has_deadline() const { return deadline_ != Clock::time_point::max(); }
  // Whether the call can end early at all (a deadline, or a cancel flag).
  bool bounded() const { return has_deadline() || cancelled_ != nullptr; }
  Clock::time_point deadline() const { return deadline_; }
  bool cancelled() const { return cancelled_ && cancelled_->load(std::memory_order_relaxed); }
  bool expired() const { return has_deadline() && Clock::now() >= deadline_; }
  // Whether work that just failed may have failed because this call ran out
  // of time: cancelled, or within kDeadlineSlack of the deadline. A timer
  // set from remaining() (curl's transfer timeout) can fire a few ms before
  // the deadline itself: a single-flight leader whose HTTP attempt "timed
  // out at the call's deadline" at 245 of 250 ms was not yet expired(), and
  // its waiters were handed its timeout instead of asking again.
  bool OutOfTime() const { return cancelled() || (has_deadline() && Clock::now() + kDeadlineSlack >= deadline_); }
  static constexpr std::chrono::milliseconds kDeadlineSlack{20};
  // Time left before the deadline, never negative; max() without one.
  // Rounded up, so that a timeout of remaining() ends at or after the
  // deadline, never just before it.
  std::chrono::milliseconds remaining() const {
    if (!has_deadline()) return std::chrono::milliseconds::max();
    return std::max(std::chrono::milliseconds(0), std::chrono::ceil<std::chrono::milliseconds>(deadline_ - Clock::now()));
  }
  // `limit`, or less when the deadline comes sooner.
  std::chrono::milliseconds Bound(std::chrono::milliseconds limit) const { return std::min(limit, remaining()); }

  // OK while the call may go on; CANCELLED or DEADLINE_EXCEEDED saying what
  // was stopped ("before backend POST http://...") otherwise.
  Status Check(std::string_view what) const {
    if (cancelled()) return {StatusCode::kCancelled, "the call was cancelled " + std::string(what)};
    if (expired()) return DeadlineExceeded("the call's deadline passed " + std::string(what));
    return Status::Ok();
  }

 private:
  Clock::time_point deadline_ = Clock::time_point::max();
  std::shared_ptr<const std::atomic<bool>> cancelled_;
};

}  // namespace grace::llm
