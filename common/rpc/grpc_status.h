// grace::Status <-> grpc::Status. The codes are numerically equal
// (common/core/status.h), so the conversion keeps code and message.
#pragma once

#include <string>
#include <string_view>

#include <grpcpp/support/status.h>

#include "common/core/status.h"

namespace grace::rpc {

inline grpc::Status ToGrpc(const Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), status.message());
}

// context ("gate Classify") is prepended to the message.
inline Status FromGrpc(const grpc::Status& status, std::string_view context = "") {
  if (status.ok()) return Status::Ok();
  std::string message = status.error_message();
  if (!context.empty()) message = std::string(context) + ": " + message;
  return Status(static_cast<StatusCode>(status.error_code()), std::move(message));
}

}  // namespace grace::rpc
