#include "common/llm/circuit_breaker.h"

#include <algorithm>

namespace grace::llm {

bool CircuitBreaker::Allow() {
  std::lock_guard lock(mu_);
  if (!open_) return true;
  if (probing_ || Clock::now() < until_) return false;
  probing_ = true;
  return true;
}

void CircuitBreaker::Success() {
  bool changed;
  {
    std::lock_guard lock(mu_);
    changed = open_;
    open_ = false;
    probing_ = false;
    open_for_ = std::chrono::milliseconds(0);
  }
  if (changed && on_change_) on_change_(false);
}

void CircuitBreaker::Failure() {
  bool changed;
  {
    std::lock_guard lock(mu_);
    changed = !open_;
    open_for_ = open_ ? std::min(max_open_, open_for_ * 2) : first_open_;
    open_ = true;
    probing_ = false;
    until_ = Clock::now() + open_for_;
  }
  if (changed && on_change_) on_change_(true);
}

bool CircuitBreaker::open() const {
  std::lock_guard lock(mu_);
  return open_;
}

}  // namespace grace::llm
