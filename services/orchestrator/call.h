// One backend call of the orchestrator: context, request and response, alive
// until its callback has run.
#pragma once

#include <google/protobuf/arena.h>
#include <grpcpp/grpcpp.h>

namespace grace::services::orchestrator {

// Request and response live on the call's arena: a batch's hundreds of
// scenes and thousands of scores are then a few blocks freed at once rather
// than one malloc each (malloc and free were ~40% of the orchestrator's CPU
// in AssessBatch before).
template <typename Req, typename Resp>
struct Call {
  google::protobuf::Arena arena;
  Req& request = *google::protobuf::Arena::CreateMessage<Req>(&arena);
  Resp& response = *google::protobuf::Arena::CreateMessage<Resp>(&arena);
  grpc::ClientContext context;
  grpc::Status status;
};

}  // namespace grace::services::orchestrator
