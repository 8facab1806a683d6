// Client channels to backend services. A target is a comma-separated address
// list ("127.0.0.1:7001,127.0.0.1:7002") or a gRPC URI such as
// "dns:///gate.grace.svc:7001"; either way calls are balanced round_robin and
// retried on UNAVAILABLE with backoff (the services' RPCs are idempotent).
// The security options (transport_security.h) pick plaintext, TLS or mTLS
// and an optional bearer token.
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include <grpcpp/grpcpp.h>

#include "common/core/status.h"
#include "common/rpc/transport_security.h"

namespace grace::rpc {

// The gRPC target string for an address list or URI; INVALID_ARGUMENT for an
// empty or malformed entry (names the entry).
StatusOr<std::string> ResolveTarget(std::string_view targets);

// service_full_name ("grace.v1.GateService") scopes the retry policy.
// Security errors name the flag (--tls-ca ...).
StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(std::string_view targets, std::string_view service_full_name,
                                                     const ChannelSecurityOptions& security = {});

}  // namespace grace::rpc
