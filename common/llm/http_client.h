// HTTP for the OpenAI-compatible backends, on libcurl: handles are pooled
// and share one connection/DNS/TLS-session cache (keep-alive across
// requests and threads), connect and total timeouts, a bound on requests in
// flight, and retries with exponential backoff and full jitter on 429, 5xx
// and timeouts, waiting at least what Retry-After asks. The caller's
// CallContext bounds it all: each attempt gets at most the time left before
// the call's deadline, a retry that cannot finish in time is not made, and
// a cancelled call stops its transfer (and closes its connection) within
// kCancelPollInterval.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "common/core/status.h"
#include "common/llm/call_context.h"

namespace grace::llm {

struct HttpOptions {
  int connect_timeout_ms = 3000;
  int total_timeout_ms = 60000;  // per attempt
  int max_retries = 3;           // attempts = 1 + max_retries
  int backoff_initial_ms = 250;
  int backoff_max_ms = 8000;
  int retry_after_max_ms = 30000;  // a longer Retry-After gives up at once
  int max_concurrency = 16;        // requests in flight across all threads
  // A longer answer body is cut off and the call fails (not retried): one
  // misbehaving backend must not grow grace-llm's memory without bound.
  int64_t max_response_bytes = int64_t{1} << 20;
};

// Bodies of failed or malformed answers go to the log only, cut to
// kLoggedBodyBytes on one line: they may echo the prompt, account or key
// details, and callers of the gRPC API must not see them.
inline constexpr size_t kLoggedBodyBytes = 200;
std::string BodyExcerpt(std::string_view body);
// spdlog::warn "<url> answered <what>: <excerpt>".
void LogBodyExcerpt(std::string_view url, std::string_view what, std::string_view body);

struct HttpResponse {
  long status = 0;
  std::string content_type;
  std::string body;
  int attempts = 1;
};

class HttpClient {
 public:
  explicit HttpClient(HttpOptions options);
  ~HttpClient();
  HttpClient(const HttpClient&) = delete;
  HttpClient& operator=(const HttpClient&) = delete;

  // POSTs body as application/json. A 2xx answer is returned whatever its
  // content; other outcomes after retries are errors:
  //   429 -> RESOURCE_EXHAUSTED, 5xx / connection failure -> UNAVAILABLE,
  //   timeout -> DEADLINE_EXCEEDED, 401/403 -> PERMISSION_DENIED,
  //   other 4xx -> FAILED_PRECONDITION. The body of a failed answer is
  //   logged (LogBodyExcerpt) but not put into the Status.
  //   the call's deadline -> DEADLINE_EXCEEDED, cancelled -> CANCELLED.
  // `headers` ("Authorization: Bearer ...") are sent but never logged.
  StatusOr<HttpResponse> PostJson(const std::string& url, const std::string& body,
                                  const std::vector<std::string>& headers, const CallContext& call = {});

  const HttpOptions& options() const { return options_; }
  int64_t attempts() const;  // HTTP attempts made, retries included

 private:
  struct Attempt;
  struct Handle;  // a curl easy handle and the multi handle that drives it
  // Waits for a free slot under max_concurrency, at most until the call's
  // deadline.
  StatusOr<Handle*> AcquireHandle(const CallContext& call, const std::string& url);
  void ReleaseHandle(Handle* handle);
  Attempt PostOnce(Handle& handle, const std::string& url, const std::string& body,
                   const std::vector<std::string>& headers, const CallContext& call);

  HttpOptions options_;
  void* share_ = nullptr;
  std::mutex share_mu_[8];  // one per curl_lock_data kind
  std::mutex mu_;
  std::condition_variable cv_;
  int in_flight_ = 0;
  std::vector<Handle*> idle_;
  int64_t attempts_ = 0;

  friend void HttpShareLock(void*, int, int, void*);
  friend void HttpShareUnlock(void*, int, void*);
};

}  // namespace grace::llm
