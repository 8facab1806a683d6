// The shape of every unary call of a model service (grace-gate,
// grace-autoencoder): admitted within the call limits, then the domain
// function on the model snapshot the call started with, so that a SIGHUP
// reload changes only later calls.
#pragma once

#include <string>
#include <string_view>
#include <utility>

#include <grpcpp/grpcpp.h>

#include "common/rpc/grpc_status.h"
#include "common/rpc/limits.h"
#include "common/rpc/reloadable.h"

namespace grace::rpc {

// UNAVAILABLE while `service` has no model: "<service> model is not loaded
// yet (see --model)". A client may retry another replica.
inline grpc::Status ModelNotLoaded(std::string_view service) {
  return grpc::Status(grpc::StatusCode::UNAVAILABLE,
                      std::string(service) + " model is not loaded yet (see --model)");
}

// Finishes the call with work(model) (a grace::Status), or with the
// refusal of limits.Admit(items, field) (more than --max-batch-items in
// `field`, or beyond --max-inflight), or with ModelNotLoaded(service). The
// in-flight slot is held until Finish.
template <typename Model, typename Work>
grpc::ServerUnaryReactor* ServeModelCall(grpc::CallbackServerContext* context, const Reloadable<Model>& model,
                                         const CallLimits& limits, int items, std::string_view field,
                                         std::string_view service, Work&& work) {
  auto* reactor = context->DefaultReactor();
  InflightLimiter::Token token;
  if (grpc::Status admit = limits.Admit(items, field, &token); !admit.ok()) {
    reactor->Finish(admit);
    return reactor;
  }
  const auto loaded = model.current();
  reactor->Finish(loaded ? ToGrpc(std::forward<Work>(work)(*loaded->model)) : ModelNotLoaded(service));
  return reactor;
}

}  // namespace grace::rpc
