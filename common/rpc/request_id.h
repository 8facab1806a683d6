// x-request-id: one id per client call, so an operator can follow one
// robot's request through the four services' logs. The orchestrator takes
// the client's id (when it is short and plain enough to be put in a log
// line as it is) or makes one, returns it in the initial metadata and sends
// it with every backend call; each service writes it into every log line
// about the call: ScopedRequestId marks the thread working on it, and the
// log pattern of SetupLogging prints the mark ("[req ID] ").
#pragma once

#include <string>
#include <string_view>

#include <grpcpp/grpcpp.h>

#include "common/core/log_mark.h"

namespace grace::rpc {

inline constexpr char kRequestIdHeader[] = "x-request-id";
inline constexpr size_t kMaxRequestIdBytes = 128;

// 1..128 bytes of letters, digits and . _ : - (no spaces, quotes or control
// characters: the id goes into log lines and error messages as it is).
bool IsValidRequestId(std::string_view id);
// 32 random hex digits.
std::string NewRequestId();
// The caller's x-request-id when valid, else "".
std::string ClientRequestId(const grpc::ServerContextBase& context);

// While alive, log lines from this thread carry the id (an empty id marks
// nothing); nests.
using ScopedRequestId = ScopedLogMark;
// This thread's mark ("" when none).
inline std::string_view CurrentRequestId() { return CurrentLogMark(); }

// " (request id ID)" for error messages; "" for an empty id.
std::string RequestIdSuffix(std::string_view id);

}  // namespace grace::rpc
