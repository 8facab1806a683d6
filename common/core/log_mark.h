// A per-thread mark that log lines carry: the x-request-id of the call the
// thread works on (common/rpc/request_id.h sets it, the log pattern of
// rpc::SetupLogging prints it). Here, without gRPC, so that the libraries
// which hand a call's work to other threads (llm::ParallelFor) can carry it
// along.
#pragma once

#include <string>
#include <string_view>

namespace grace {

// While alive, this thread's mark is `mark` ("" = none); the previous mark
// comes back at destruction (they nest).
class ScopedLogMark {
 public:
  explicit ScopedLogMark(std::string_view mark);
  ~ScopedLogMark();
  ScopedLogMark(const ScopedLogMark&) = delete;
  ScopedLogMark& operator=(const ScopedLogMark&) = delete;

 private:
  std::string previous_;
};

// This thread's mark ("" when none).
std::string_view CurrentLogMark();

}  // namespace grace
