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

#include "common/core/status.h"
#include "services/orchestrator/backends.h"

namespace grace::services::orchestrator {

using Deadline = std::chrono::system_clock::time_point;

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
  google::protobuf::Arena arena;
  typename Method::Request& request = *google::protobuf::Arena::CreateMessage<typename Method::Request>(&arena);
  typename Method::Response& response = *google::protobuf::Arena::CreateMessage<typename Method::Response>(&arena);
  grpc::ClientContext context;
  // Set when the call has completed: the backend's gRPC code, and the
  // failure as Backends::Describe words it (OK when the call succeeded).
  grpc::StatusCode code = grpc::StatusCode::OK;
  Status status;
};

// Starts the call; done(call) runs once, on a gRPC thread, when it has
// completed.
template <typename Method, typename Done>
void Invoke(Backends& backends, Deadline deadline, std::shared_ptr<BackendCall<Method>> call, Done done) {
  using Clock = std::chrono::steady_clock;
  call->context.set_deadline(deadline);
  const auto begin = Clock::now();
  BackendCall<Method>* raw = call.get();
  // Aliasing pointer: ~Backends may keep the call (and its context) alive
  // while it cancels it.
  auto in_flight = std::make_shared<Backends::InFlight>(
      &backends, std::weak_ptr<grpc::ClientContext>(std::shared_ptr<grpc::ClientContext>(call, &raw->context)));
  if (backends.shutting_down()) {
    call->code = grpc::StatusCode::UNAVAILABLE;
    call->status = Unavailable(std::string(BackendName(Method::kBackend)) + " backend: the orchestrator is shutting down");
    in_flight->Unregister();
    done(*call);
    return;
  }
  Method::Start(backends, &raw->context, &raw->request, &raw->response,
                [&backends, in_flight = std::move(in_flight), begin, call = std::move(call),
                 done = std::move(done)](grpc::Status status) mutable {
                  backends.Observe(Method::kBackend, status.error_code(), Clock::now() - begin);
                  call->code = status.error_code();
                  if (!status.ok()) call->status = backends.Describe(Method::kBackend, status);
                  done(*call);
                  // The context goes before `done` and the token (both
                  // released with this callback), so ~Backends never races
                  // the destruction of a context on its channels; it is
                  // unregistered first, so ~Backends never cancels a freed one.
                  in_flight->Unregister();
                  call.reset();
                });
}

}  // namespace grace::services::orchestrator
