#include "services/orchestrator/backends.h"

#include "common/rpc/channel.h"
#include "common/rpc/grpc_status.h"
#include "common/rpc/metrics.h"

#include <vector>

namespace grace::services::orchestrator {
namespace {

constexpr std::array<std::string_view, kBackendCount> kNames = {"gate", "llm", "autoencoder"};
constexpr std::array<std::string_view, kBackendCount> kFlags = {"--gate", "--llm", "--autoencoder"};
constexpr std::array<std::string_view, kBackendCount> kEnv = {"GRACE_GATE", "GRACE_LLM", "GRACE_AUTOENCODER"};
constexpr std::array<std::string_view, kBackendCount> kServices = {
    "grace.v1.GateService", "grace.v1.LlmService", "grace.v1.AutoencoderService"};

}  // namespace

std::string_view BackendName(Backend backend) { return kNames[static_cast<int>(backend)]; }

StatusOr<std::unique_ptr<Backends>> Backends::Create(const BackendTargets& targets,
                                                     prometheus::Registry* registry) {
  std::unique_ptr<Backends> b(new Backends());
  b->targets_ = {targets.gate, targets.llm, targets.autoencoder};
  std::array<std::shared_ptr<grpc::Channel>, kBackendCount> channels;
  for (int i = 0; i < kBackendCount; ++i) {
    auto channel = rpc::MakeChannel(b->targets_[i], kServices[i], targets.security);
    // The message names the flag: "--gate: ...".
    if (!channel.ok()) return channel.status().WithContext(kFlags[i]);
    channels[i] = std::move(*channel);
  }
  b->gate_channel_ = channels[0];
  b->llm_channel_ = channels[1];
  b->autoencoder_channel_ = channels[2];
  b->gate_ = grace::v1::GateService::NewStub(b->gate_channel_);
  b->llm_ = grace::v1::LlmService::NewStub(b->llm_channel_);
  b->autoencoder_ = grace::v1::AutoencoderService::NewStub(b->autoencoder_channel_);
  if (registry != nullptr) {
    b->requests_ = &prometheus::BuildCounter()
                        .Name("grace_orchestrator_backend_requests_total")
                        .Help("Calls from the orchestrator to its backends, by backend and gRPC code")
                        .Register(*registry);
    auto& durations = prometheus::BuildHistogram()
                          .Name("grace_orchestrator_backend_duration_seconds")
                          .Help("Backend call latency seen by the orchestrator (retries included)")
                          .Register(*registry);
    for (int i = 0; i < kBackendCount; ++i) {
      b->durations_[i] = &durations.Add({{"backend", std::string(kNames[i])}}, rpc::RpcLatencyBuckets());
    }
  }
  return b;
}

Backends::InFlight::InFlight(Backends* backends, std::weak_ptr<grpc::ClientContext> context)
    : backends_(backends) {
  std::lock_guard<std::mutex> lock(backends_->in_flight_mu_);
  ++backends_->in_flight_;
  if (!context.expired()) {
    backends_->contexts_.emplace(this, std::move(context));
    registered_ = true;
  }
}

void Backends::InFlight::Unregister() {
  std::lock_guard<std::mutex> lock(backends_->in_flight_mu_);
  if (registered_) backends_->contexts_.erase(this);
  registered_ = false;
}

Backends::InFlight::~InFlight() {
  std::lock_guard<std::mutex> lock(backends_->in_flight_mu_);
  if (registered_) backends_->contexts_.erase(this);
  if (--backends_->in_flight_ == 0) backends_->in_flight_cv_.notify_all();
}

Backends::~Backends() { Quiesce(); }

void Backends::Quiesce() {
  // A bounded wait would let late callbacks touch freed stubs; an unbounded
  // one could hang on a slow backend. Cancelling every call still in flight
  // makes each complete promptly, so waiting for all of them is both safe
  // and quick.
  shutting_down_.store(true, std::memory_order_release);
  std::vector<std::shared_ptr<grpc::ClientContext>> live;
  {
    std::lock_guard<std::mutex> lock(in_flight_mu_);
    for (auto& [token, context] : contexts_) {
      if (auto c = context.lock()) live.push_back(std::move(c));
    }
  }
  for (auto& context : live) context->TryCancel();
  live.clear();  // may destroy contexts: the channels are still alive here
  std::unique_lock<std::mutex> lock(in_flight_mu_);
  in_flight_cv_.wait(lock, [this] { return in_flight_ == 0; });
}

void Backends::Observe(Backend backend, grpc::StatusCode code, std::chrono::steady_clock::duration elapsed) {
  if (requests_ == nullptr) return;
  const int i = static_cast<int>(backend);
  const int c = (code >= 0 && code < kCodes) ? static_cast<int>(code) : static_cast<int>(grpc::StatusCode::UNKNOWN);
  prometheus::Counter* counter = counters_[i][c].load(std::memory_order_acquire);
  if (counter == nullptr) {
    // Family::Add returns the same counter for the same labels, so racing
    // first uses agree.
    counter = &requests_->Add({{"backend", std::string(kNames[i])}, {"code", std::string(rpc::GrpcCodeName(c))}});
    counters_[i][c].store(counter, std::memory_order_release);
  }
  counter->Increment();
  durations_[i]->Observe(std::chrono::duration<double>(elapsed).count());
}

Status Backends::Describe(Backend backend, const grpc::Status& status) const {
  const int i = static_cast<int>(backend);
  const std::string where = std::string(kNames[i]) + " backend (" + std::string(kFlags[i]) + " " + targets_[i] +
                            ", env " + std::string(kEnv[i]) + ")";
  const std::string& msg = status.error_message();
  switch (status.error_code()) {
    case grpc::StatusCode::UNAVAILABLE:
      return Unavailable(where + " is unavailable: " + msg + "; start it or point " + std::string(kFlags[i]) +
                         " at a running " + std::string(kServices[i]));
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return DeadlineExceeded(where + " did not answer before the deadline");
    case grpc::StatusCode::UNAUTHENTICATED:
    case grpc::StatusCode::PERMISSION_DENIED:
      // The orchestrator's own identity was refused: a deployment error, not
      // the caller's (whose credentials the orchestrator already accepted).
      return FailedPrecondition(where + " refused the orchestrator's credentials (" +
                                std::string(rpc::GrpcCodeName(static_cast<int>(status.error_code()))) + ": " + msg +
                                "); give the orchestrator --tls-client-cert/--tls-client-key or --token-file that the "
                                "backend's --auth-tokens grants 'internal'");
    case grpc::StatusCode::UNIMPLEMENTED:
      return FailedPrecondition(where + " does not serve " + std::string(kServices[i]) + ": " + msg);
    default:
      return rpc::FromGrpc(status, kNames[i]);
  }
}

}  // namespace grace::services::orchestrator
