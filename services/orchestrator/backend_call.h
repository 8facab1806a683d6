// The orchestrator's one way to call a backend, used by Assess, Explain and
// GetModelInfo alike: a BackendCall (context, request and response, alive
// until its callback has run) started by Invoke, which sets the deadline,
// records the backend metrics, holds a Backends::InFlight token, and turns
// a failure into the Status the orchestrator's client should see
// (Backends::Describe) once, for every caller.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <utility>

#include <google/protobuf/arena.h>
#include <grpcpp/grpcpp.h>

#include <spdlog/spdlog.h>

#include "common/core/status.h"
#include "common/rpc/tsan_handover.h"
#include "common/rpc/request_id.h"
#include "services/orchestrator/backends.h"
#include "services/orchestrator/call_scope.h"

namespace grace::services::orchestrator {

// The client's deadline, or now + default_timeout when it set none.
Deadline DeadlineFor(const grpc::CallbackServerContext& context, std::chrono::milliseconds default_timeout);
// The same from the client's deadline as read from its context (which a
// stream's later groups must not touch: it is freed after OnDone).
Deadline DeadlineFor(Deadline client, std::chrono::milliseconds default_timeout);

// The backend methods the orchestrator calls: the messages, the backend (for
// metrics and messages) and how to start the call on its stub.
using GrpcDone = std::function<void(grpc::Status)>;
template <Backend B, typename Req, typename Resp>
struct BackendMethod {
  using Request = Req;
  using Response = Resp;
  static constexpr Backend kBackend = B;
};

struct GateClassify : BackendMethod<Backend::kGate, grace::v1::ClassifyRequest, grace::v1::ClassifyResponse> {
  static void Start(Backends& b, grpc::ClientContext* c, const Request* q, Response* r, GrpcDone done) {
    b.gate().async()->Classify(c, q, r, std::move(done));
  }
};
struct LlmScore : BackendMethod<Backend::kLlm, grace::v1::ScoreRequest, grace::v1::ScoreResponse> {
  static void Start(Backends& b, grpc::ClientContext* c, const Request* q, Response* r, GrpcDone done) {
    b.llm().async()->Score(c, q, r, std::move(done));
  }
};
struct LlmLabelExplanation : BackendMethod<Backend::kLlm, grace::v1::LabelExplanationRequest,
                                           grace::v1::LabelExplanationResponse> {
  static void Start(Backends& b, grpc::ClientContext* c, const Request* q, Response* r, GrpcDone done) {
    b.llm().async()->LabelExplanation(c, q, r, std::move(done));
  }
};
struct AutoencoderCorrect
    : BackendMethod<Backend::kAutoencoder, grace::v1::CorrectRequest, grace::v1::CorrectResponse> {
  static void Start(Backends& b, grpc::ClientContext* c, const Request* q, Response* r, GrpcDone done) {
    b.autoencoder().async()->Correct(c, q, r, std::move(done));
  }
};
struct AutoencoderExplain
    : BackendMethod<Backend::kAutoencoder, grace::v1::ExplainRequest, grace::v1::ExplainResponse> {
  static void Start(Backends& b, grpc::ClientContext* c, const Request* q, Response* r, GrpcDone done) {
    b.autoencoder().async()->Explain(c, q, r, std::move(done));
  }
};
template <Backend B>
struct BackendModelInfo : BackendMethod<B, grace::v1::GetModelInfoRequest, grace::v1::ModelInfo> {
  using Request = grace::v1::GetModelInfoRequest;
  using Response = grace::v1::ModelInfo;
  static void Start(Backends& b, grpc::ClientContext* c, const Request* q, Response* r, GrpcDone done) {
    if constexpr (B == Backend::kGate) b.gate().async()->GetModelInfo(c, q, r, std::move(done));
    if constexpr (B == Backend::kLlm) b.llm().async()->GetModelInfo(c, q, r, std::move(done));
    if constexpr (B == Backend::kAutoencoder) b.autoencoder().async()->GetModelInfo(c, q, r, std::move(done));
  }
};

// Request and response live on the call's arena: a batch's hundreds of
// scenes and thousands of scores are then a few blocks freed at once rather
// than one malloc each (malloc and free were ~40% of the orchestrator's CPU
// in AssessBatch before).
template <typename Method>
struct BackendCall {
  // User-provided, so that make_shared does not zero the whole object before
  // constructing it (value-initialisation): every member has an initialiser,
  // and that memset wrote over the ClientContext's memory on this thread,
  // which gRPC then reads on its completion thread (a TSan report of gRPC's
  // own reads, and a wasted 600-byte fill per backend call).
  BackendCall() {}  // NOLINT(modernize-use-equals-default): = default would value-initialise
  // First member, so destroyed last: whichever thread drops the last
  // reference (the callback, a client cancel, ~Backends) frees the context
  // while the token still keeps the channels alive.
  std::unique_ptr<Backends::InFlight> in_flight;
  google::protobuf::Arena arena;
  typename Method::Request& request = *google::protobuf::Arena::CreateMessage<typename Method::Request>(&arena);
  typename Method::Response& response = *google::protobuf::Arena::CreateMessage<typename Method::Response>(&arena);
  grpc::ClientContext context;
  // Set when the call has completed: the backend's gRPC code, and the
  // failure as Backends::Describe words it (OK when the call succeeded).
  grpc::StatusCode code = grpc::StatusCode::OK;
  Status status;
  // The client call's cancellation and this call's registration there.
  std::shared_ptr<CallCancellation> cancellation;
  uint64_t cancel_id = 0;

  // Before the context may be freed: neither ~Backends nor a client cancel
  // may reach it afterwards.
  void Unregister() {
    if (in_flight) in_flight->Unregister();
    if (cancellation && cancel_id != 0) cancellation->Unregister(cancel_id);
    cancel_id = 0;
  }
};

// Ends the call at once with `code` and `message` (never started).
template <typename Method, typename Done>
void FailUnstarted(BackendCall<Method>& call, grpc::StatusCode code, Status status, Done& done) {
  call.code = code;
  call.status = std::move(status);
  call.Unregister();
  done(call);
}

// Starts the call; done(call) runs once, on a gRPC thread (or inline when
// the call cannot start), when it has completed. The call carries the
// scope's deadline and x-request-id and is cancelled with the client call.
template <typename Method, typename Done>
void Invoke(Backends& backends, const CallScope& scope, std::shared_ptr<BackendCall<Method>> call, Done done) {
  using Clock = std::chrono::steady_clock;
  call->context.set_deadline(scope.deadline);
  if (!scope.request_id.empty()) call->context.AddMetadata(rpc::kRequestIdHeader, scope.request_id);
  const auto begin = Clock::now();
  BackendCall<Method>* raw = call.get();
  // Aliasing pointer: ~Backends and a client cancel may keep the call (and
  // its context) alive while they cancel it.
  const std::shared_ptr<grpc::ClientContext> context(call, &raw->context);
  raw->in_flight = std::make_unique<Backends::InFlight>(&backends, context);
  const std::string backend(BackendName(Method::kBackend));
  if (backends.shutting_down()) {
    return FailUnstarted(*raw, grpc::StatusCode::UNAVAILABLE,
                         Unavailable(backend + " backend: the orchestrator is shutting down"),
                         done);
  }
  if (scope.cancellation) {
    raw->cancellation = scope.cancellation;
    raw->cancel_id = scope.cancellation->Register(context);
    if (raw->cancel_id == 0) {
      return FailUnstarted(*raw, grpc::StatusCode::CANCELLED,
                           Status(StatusCode::kCancelled, backend + " backend not asked: the client call was cancelled"),
                           done);
    }
  }
  // gRPC runs a unary callback call's callback once the call has completed,
  // after it has sent the request that this thread wrote: the call (and
  // what this thread did before) is the callback's from its first line.
  rpc::tsan::HandOver(raw, rpc::tsan::Edge::kStart);
  Method::Start(backends, &raw->context, &raw->request, &raw->response,
                [&backends, begin, call = std::move(call), done = std::move(done),
                 request_id = scope.request_id](grpc::Status status) mutable {
                  rpc::tsan::TakeOver(call.get(), rpc::tsan::Edge::kStart);
                  backends.Observe(Method::kBackend, status.error_code(), Clock::now() - begin);
                  call->code = status.error_code();
                  const rpc::ScopedRequestId mark(request_id);
                  if (!status.ok()) {
                    call->status = backends.Describe(Method::kBackend, status);
                    // A cancel is the client's doing, not a backend fault. The
                    // mark puts the request id into the line.
                    if (status.error_code() != grpc::StatusCode::CANCELLED) {
                      spdlog::warn("{}", call->status.message());
                    }
                  }
                  done(*call);
                  // Unregistered before the context can go, so ~Backends and a
                  // client cancel never reach a freed one; the context goes
                  // before the in-flight token (BackendCall's member order).
                  call->Unregister();
                  call.reset();
                });
}

}  // namespace grace::services::orchestrator
