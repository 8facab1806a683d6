#include "common/rpc/limits.h"

#include <thread>

namespace grace::rpc {

void AddLimitFlags(CLI::App& app, ServerLimits& l) {
  app.add_option("--max-receive-bytes", l.max_receive_bytes,
                 "Largest request message accepted (bytes); larger ones get RESOURCE_EXHAUSTED")
      ->envname("GRACE_MAX_RECEIVE_BYTES")
      ->check(CLI::Range(1024, 1 << 30))
      ->capture_default_str();
  app.add_option("--max-concurrent-streams", l.max_concurrent_streams,
                 "Calls one client connection may have open at once (HTTP/2 streams)")
      ->envname("GRACE_MAX_CONCURRENT_STREAMS")
      ->check(CLI::Range(1, 1 << 20))
      ->capture_default_str();
  app.add_option("--max-inflight", l.max_inflight,
                 "Calls handled at once; beyond, RESOURCE_EXHAUSTED at once (0 = no limit)")
      ->envname("GRACE_MAX_INFLIGHT")
      ->check(CLI::Range(0, 1 << 24))
      ->capture_default_str();
  app.add_option("--max-batch-items", l.max_batch_items,
                 "Scenes or items in one batched call; more is INVALID_ARGUMENT (clients split)")
      ->envname("GRACE_MAX_BATCH_ITEMS")
      ->check(CLI::Range(1, 1 << 24))
      ->capture_default_str();
}

void ApplyLimits(grpc::ServerBuilder& builder, const ServerLimits& l) {
  builder.SetMaxReceiveMessageSize(l.max_receive_bytes);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, l.max_concurrent_streams);
}

Status CheckBatchItems(int items, int max, std::string_view field) {
  if (items <= max) return Status::Ok();
  return InvalidArgument(std::string(field) + " has " + std::to_string(items) + " items; at most " +
                         std::to_string(max) + " per call (--max-batch-items, GRACE_MAX_BATCH_ITEMS): split the batch");
}

InflightLimiter::Token InflightLimiter::TryAcquire() {
  last_arrival_ns_.store(std::chrono::steady_clock::now().time_since_epoch().count(), std::memory_order_relaxed);
  if (draining()) return nullptr;
  const int now = in_flight_.fetch_add(1, std::memory_order_acq_rel) + 1;
  if (max_ > 0 && now > max_) {
    in_flight_.fetch_sub(1, std::memory_order_acq_rel);
    return nullptr;
  }
  // A shared_ptr with no object: its deleter gives the slot back.
  return Token(static_cast<void*>(this), [](void* self) {
    static_cast<InflightLimiter*>(self)->in_flight_.fetch_sub(1, std::memory_order_acq_rel);
  });
}

grpc::Status InflightLimiter::Refusal() const {
  if (draining()) {
    return grpc::Status(grpc::StatusCode::UNAVAILABLE,
                        std::string(kDrainRefusalPrefix) +
                            ": the call was not started; retry, another replica may answer");
  }
  return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                      "overloaded: " + std::to_string(max_) +
                          " calls already in flight (--max-inflight, GRACE_MAX_INFLIGHT); retry with backoff");
}

bool InflightLimiter::WaitQuiet(std::chrono::milliseconds quiet,
                                std::chrono::steady_clock::time_point deadline) const {
  using Clock = std::chrono::steady_clock;
  for (;;) {
    const auto now = Clock::now();
    const auto last = Clock::time_point(Clock::duration(last_arrival_ns_.load(std::memory_order_relaxed)));
    if (in_flight() == 0 && now - last >= quiet) return true;
    if (now >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

grpc::Status CallLimits::Admit(int items, std::string_view field, InflightLimiter::Token* token) const {
  if (const Status s = CheckBatchItems(items, max_batch_items, field); !s.ok()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, s.message());
  }
  if (inflight == nullptr) return grpc::Status::OK;
  *token = inflight->TryAcquire();
  return *token ? grpc::Status::OK : inflight->Refusal();
}

}  // namespace grace::rpc
