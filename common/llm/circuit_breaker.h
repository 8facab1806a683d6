// A circuit breaker for a cache tier that may go away (Redis killed, a
// SQLite file locked by another process): after a failure the tier is
// skipped for a cool-down instead of every lookup paying a connect timeout,
// then one call probes it; success closes the circuit, failure opens it
// again for twice as long (up to max_open). Transitions are reported to a
// callback (logs and metrics: one line per change, none per lookup).
#pragma once

#include <chrono>
#include <functional>
#include <mutex>

namespace grace::llm {

class CircuitBreaker {
 public:
  using Clock = std::chrono::steady_clock;
  // on_change(open) runs on the thread that changed the state, outside the lock.
  CircuitBreaker(std::chrono::milliseconds first_open = std::chrono::milliseconds(500),
                 std::chrono::milliseconds max_open = std::chrono::milliseconds(10000),
                 std::function<void(bool open)> on_change = nullptr)
      : first_open_(first_open), max_open_(max_open), on_change_(std::move(on_change)) {}

  void set_on_change(std::function<void(bool open)> on_change) { on_change_ = std::move(on_change); }

  // Whether this call may use the tier: always while closed; while open,
  // only one probe once the cool-down is over.
  bool Allow();
  void Success();
  void Failure();
  bool open() const;

 private:
  const std::chrono::milliseconds first_open_, max_open_;
  std::function<void(bool)> on_change_;
  mutable std::mutex mu_;
  bool open_ = false;
  bool probing_ = false;
  std::chrono::milliseconds open_for_{0};
  Clock::time_point until_{};
};

}  // namespace grace::llm
