#include "common/rpc/rate_limiter.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace grace::rpc {

void AddClientRateFlags(CLI::App& app, ClientRateOptions& o) {
  app.add_option("--client-rate", o.rate,
                 "Scenes per second each client (auth client id, else peer address) may send; beyond, "
                 "RESOURCE_EXHAUSTED at once (0 = no per-client limit)")
      ->envname("GRACE_CLIENT_RATE")
      ->check(CLI::Range(0.0, 1e9))
      ->capture_default_str();
  app.add_option("--client-burst", o.burst,
                 "Scenes a client may send at once after an idle spell (0 = one second's worth of --client-rate)")
      ->envname("GRACE_CLIENT_BURST")
      ->check(CLI::Range(0.0, 1e9))
      ->capture_default_str();
  app.add_option("--max-tracked-clients", o.max_tracked_clients,
                 "Clients whose rate is tracked at once; the least recently seen is forgotten beyond")
      ->envname("GRACE_MAX_TRACKED_CLIENTS")
      ->check(CLI::Range(1, 1 << 24))
      ->capture_default_str();
}

ClientRateLimiter::ClientRateLimiter(ClientRateOptions options) : options_(options) {}

Status ClientRateLimiter::Take(std::string_view client, double cost, Clock::time_point now) {
  if (!enabled()) return Status::Ok();
  const double burst = options_.effective_burst();
  std::lock_guard<std::mutex> lock(mu_);
  auto it = buckets_.find(std::string(client));
  if (it == buckets_.end()) {
    if (buckets_.size() >= static_cast<size_t>(std::max(1, options_.max_tracked_clients))) {
      buckets_.erase(lru_.back());
      lru_.pop_back();
    }
    lru_.emplace_front(client);
    it = buckets_.emplace(lru_.front(), Bucket{burst, now, lru_.begin()}).first;
  } else {
    lru_.splice(lru_.begin(), lru_, it->second.lru);
    const double elapsed = std::chrono::duration<double>(now - it->second.refilled).count();
    if (elapsed > 0) {
      it->second.tokens = std::min(burst, it->second.tokens + elapsed * options_.rate);
      it->second.refilled = now;
    }
  }
  Bucket& b = it->second;
  const double need = std::min(cost, burst);
  if (b.tokens + 1e-9 < need) {
    const double wait_s = (need - b.tokens) / options_.rate;
    return ResourceExhausted(fmt::format(
        "client '{}' is over its rate: {} scenes asked, {:.1f} of {:g} available at {:g} scenes/s "
        "(--client-rate, GRACE_CLIENT_RATE; --client-burst {:g}); retry in {:.0f} ms",
        client, cost, std::max(0.0, b.tokens), burst, options_.rate, burst, std::ceil(wait_s * 1000)));
  }
  b.tokens -= cost;
  return Status::Ok();
}

size_t ClientRateLimiter::tracked() const {
  std::lock_guard<std::mutex> lock(mu_);
  return buckets_.size();
}

}  // namespace grace::rpc
