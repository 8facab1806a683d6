// A client for the standard gRPC health checking protocol
// (grpc.health.v1.Health/Check), used by launchers, probes and tests.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "common/core/status.h"
#include "common/rpc/transport_security.h"

namespace grace::rpc {

enum class HealthState { kUnknown, kServing, kNotServing, kServiceUnknown };

// One Check call with the given timeout; an unreachable server is UNAVAILABLE.
StatusOr<HealthState> CheckHealth(const std::shared_ptr<grpc::Channel>& channel, const std::string& service,
                                  std::chrono::milliseconds timeout);

// Polls until SERVING or the timeout passes; the last error names the target.
// security: the channel's TLS options (health needs no token, but an mTLS
// server still wants a client certificate in the handshake).
Status WaitUntilServing(const std::string& target, std::chrono::milliseconds timeout,
                        const ChannelSecurityOptions& security = {});

}  // namespace grace::rpc
