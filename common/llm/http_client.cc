#include "common/llm/http_client.h"

#include <curl/curl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include <spdlog/spdlog.h>

namespace grace::llm {

void HttpShareLock(void*, int data, int, void* user) {
  static_cast<HttpClient*>(user)->share_mu_[data % 8].lock();
}
void HttpShareUnlock(void*, int data, void* user) {
  static_cast<HttpClient*>(user)->share_mu_[data % 8].unlock();
}

namespace {

void GlobalInit() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

extern "C" void LockThunk(CURL* h, curl_lock_data d, curl_lock_access a, void* u) {
  HttpShareLock(h, static_cast<int>(d), static_cast<int>(a), u);
}
extern "C" void UnlockThunk(CURL* h, curl_lock_data d, void* u) { HttpShareUnlock(h, static_cast<int>(d), u); }

// The answer body, at most `max` bytes: returning less than it was given
// makes curl stop the transfer with CURLE_WRITE_ERROR.
struct BodySink {
  std::string* body;
  size_t max;
  bool too_big = false;
};

size_t WriteBody(char* data, size_t size, size_t n, void* user) {
  auto* sink = static_cast<BodySink*>(user);
  if (sink->body->size() + size * n > sink->max) {
    sink->too_big = true;
    return 0;
  }
  sink->body->append(data, size * n);
  return size * n;
}

struct Headers {
  std::string content_type;
  double retry_after_s = -1;
};

std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == '\r' || s.back() == '\n' || s.back() == ' ')) s.pop_back();
  size_t b = 0;
  while (b < s.size() && s[b] == ' ') ++b;
  return s.substr(b);
}

size_t ReadHeader(char* data, size_t size, size_t n, void* user) {
  auto* h = static_cast<Headers*>(user);
  std::string line(data, size * n);
  auto colon = line.find(':');
  if (colon != std::string::npos) {
    std::string name = line.substr(0, colon);
    std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::tolower(c); });
    std::string value = Trim(line.substr(colon + 1));
    if (name == "retry-after") {
      char* end = nullptr;
      double s = std::strtod(value.c_str(), &end);
      if (end != value.c_str() && *end == '\0' && s >= 0) {
        h->retry_after_s = s;
      } else if (time_t when = curl_getdate(value.c_str(), nullptr); when > 0) {
        h->retry_after_s = std::max(0.0, std::difftime(when, std::time(nullptr)));
      }
    } else if (name == "content-type") {
      h->content_type = value;
    }
  }
  return size * n;
}

bool Retriable(long status) { return status == 429 || status == 408 || (status >= 500 && status <= 599); }

}  // namespace

std::string BodyExcerpt(std::string_view body) {
  std::string e(body.substr(0, kLoggedBodyBytes));
  for (char& c : e) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return body.size() > kLoggedBodyBytes ? e + "..." : e;
}

void LogBodyExcerpt(std::string_view url, std::string_view what, std::string_view body) {
  spdlog::warn("{} answered {}: {}", url, what, BodyExcerpt(body));
}

struct HttpClient::Attempt {
  CURLcode curl = CURLE_OK;
  std::string curl_error;
  HttpResponse response;
  double retry_after_s = -1;
  bool cancelled = false;      // the call was cancelled; the transfer was stopped
  bool cut_by_deadline = false;  // the attempt's timeout was the call's deadline
  bool too_big = false;          // the body passed max_response_bytes
};

struct HttpClient::Handle {
  CURL* easy = curl_easy_init();
  CURLM* multi = curl_multi_init();
  ~Handle() {
    curl_multi_cleanup(multi);
    curl_easy_cleanup(easy);
  }
};

HttpClient::HttpClient(HttpOptions options) : options_(options) {
  GlobalInit();
  options_.max_concurrency = std::max(1, options_.max_concurrency);
  CURLSH* share = curl_share_init();
  curl_share_setopt(share, CURLSHOPT_LOCKFUNC, LockThunk);
  curl_share_setopt(share, CURLSHOPT_UNLOCKFUNC, UnlockThunk);
  curl_share_setopt(share, CURLSHOPT_USERDATA, this);
  curl_share_setopt(share, CURLSHOPT_SHARE, CURL_LOCK_DATA_DNS);
  curl_share_setopt(share, CURLSHOPT_SHARE, CURL_LOCK_DATA_SSL_SESSION);
  curl_share_setopt(share, CURLSHOPT_SHARE, CURL_LOCK_DATA_CONNECT);
  share_ = share;
}

HttpClient::~HttpClient() {
  for (Handle* h : idle_) delete h;
  curl_share_cleanup(static_cast<CURLSH*>(share_));
}

int64_t HttpClient::attempts() const {
  std::lock_guard lock(const_cast<std::mutex&>(mu_));
  return attempts_;
}

StatusOr<HttpClient::Handle*> HttpClient::AcquireHandle(const CallContext& call, const std::string& url) {
  std::unique_lock lock(mu_);
  while (in_flight_ >= options_.max_concurrency) {
    GRACE_RETURN_IF_ERROR(call.Check("while waiting for one of the " + std::to_string(options_.max_concurrency) +
                                     " backend requests in flight (--backend-max-concurrency) to POST " + url));
    cv_.wait_for(lock, call.Bound(kCancelPollInterval));
  }
  ++in_flight_;
  ++attempts_;
  if (!idle_.empty()) {
    Handle* h = idle_.back();
    idle_.pop_back();
    return h;
  }
  lock.unlock();
  return new Handle();
}

void HttpClient::ReleaseHandle(Handle* handle) {
  {
    std::lock_guard lock(mu_);
    --in_flight_;
    idle_.push_back(handle);
  }
  cv_.notify_one();
}

HttpClient::Attempt HttpClient::PostOnce(Handle& handle, const std::string& url, const std::string& body,
                                         const std::vector<std::string>& headers, const CallContext& call) {
  CURL* curl = handle.easy;
  // Reset keeps the connections (they live in the share); options are set
  // again below.
  curl_easy_reset(curl);
  Attempt a;
  Headers h;
  curl_slist* list = nullptr;
  list = curl_slist_append(list, "Content-Type: application/json");
  list = curl_slist_append(list, "Accept: application/json");
  // No "Expect: 100-continue" round trip before bodies over 1 KiB.
  list = curl_slist_append(list, "Expect:");
  for (const auto& header : headers) list = curl_slist_append(list, header.c_str());
  char errbuf[CURL_ERROR_SIZE] = {0};
  const std::chrono::milliseconds total(options_.total_timeout_ms);
  const std::chrono::milliseconds timeout = call.Bound(total);
  a.cut_by_deadline = timeout < total;
  // curl reads a timeout of 0 as "none".
  const long timeout_ms = std::max<long>(1, static_cast<long>(timeout.count()));
  const long connect_ms = std::max<long>(1, static_cast<long>(call.Bound(std::chrono::milliseconds(options_.connect_timeout_ms)).count()));
  curl_easy_setopt(curl, CURLOPT_SHARE, static_cast<CURLSH*>(share_));
  curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
  curl_easy_setopt(curl, CURLOPT_POST, 1L);
  curl_easy_setopt(curl, CURLOPT_POSTFIELDS, body.data());
  curl_easy_setopt(curl, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(body.size()));
  curl_easy_setopt(curl, CURLOPT_HTTPHEADER, list);
  curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT_MS, connect_ms);
  curl_easy_setopt(curl, CURLOPT_TIMEOUT_MS, timeout_ms);
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
  curl_easy_setopt(curl, CURLOPT_TCP_KEEPALIVE, 1L);
  curl_easy_setopt(curl, CURLOPT_ACCEPT_ENCODING, "");
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, WriteBody);
  BodySink sink{&a.response.body, static_cast<size_t>(std::max<int64_t>(0, options_.max_response_bytes))};
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &sink);
  curl_easy_setopt(curl, CURLOPT_HEADERFUNCTION, ReadHeader);
  curl_easy_setopt(curl, CURLOPT_HEADERDATA, &h);
  curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, errbuf);
  // The multi interface instead of curl_easy_perform, so that the transfer
  // can be given up between two polls when the call is cancelled.
  curl_multi_add_handle(handle.multi, curl);
  int running = 0;
  CURLMcode mc = curl_multi_perform(handle.multi, &running);
  while (mc == CURLM_OK && running > 0) {
    if (call.cancelled()) {
      a.cancelled = true;
      break;
    }
    mc = curl_multi_poll(handle.multi, nullptr, 0, static_cast<int>(kCancelPollInterval.count()), nullptr);
    if (mc == CURLM_OK) mc = curl_multi_perform(handle.multi, &running);
  }
  if (mc != CURLM_OK) {
    a.curl = CURLE_RECV_ERROR;
    a.curl_error = curl_multi_strerror(mc);
  } else if (!a.cancelled) {
    int left = 0;
    while (CURLMsg* m = curl_multi_info_read(handle.multi, &left)) {
      if (m->msg == CURLMSG_DONE && m->easy_handle == curl) a.curl = m->data.result;
    }
  }
  // Removing a transfer that has not finished closes its connection: the
  // server sees the client go away.
  curl_multi_remove_handle(handle.multi, curl);
  curl_slist_free_all(list);
  a.too_big = sink.too_big;
  if (a.cancelled) return a;
  if (a.curl != CURLE_OK) {
    if (a.curl_error.empty()) a.curl_error = errbuf[0] ? errbuf : curl_easy_strerror(a.curl);
  } else {
    curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &a.response.status);
  }
  a.response.content_type = h.content_type;
  a.retry_after_s = h.retry_after_s;
  return a;
}

StatusOr<HttpResponse> HttpClient::PostJson(const std::string& url, const std::string& body,
                                            const std::vector<std::string>& headers, const CallContext& call) {
  thread_local std::mt19937_64 rng(std::random_device{}());
  const int attempts = 1 + std::max(0, options_.max_retries);
  const std::string where = "backend POST " + url;
  Status last;
  for (int attempt = 1; attempt <= attempts; ++attempt) {
    const std::string tries = " (attempt " + std::to_string(attempt) + " of " + std::to_string(attempts) + ")";
    if (Status s = call.Check("before " + where + tries); !s.ok()) {
      return last.ok() ? s : Status(s.code(), s.message() + "; the attempt before: " + last.message());
    }
    GRACE_ASSIGN_OR_RETURN(Handle * handle, AcquireHandle(call, url));
    Attempt a = PostOnce(*handle, url, body, headers, call);
    ReleaseHandle(handle);
    a.response.attempts = attempt;
    if (a.cancelled) return Status(StatusCode::kCancelled, "the call was cancelled during " + where + tries);
    double retry_after_s = -1;
    if (a.curl == CURLE_OK && a.response.status >= 200 && a.response.status < 300) return std::move(a.response);
    bool retry = false;
    if (a.too_big) {
      // Asking again would fetch the same oversized answer.
      return FailedPrecondition(where + " answered more than " + std::to_string(options_.max_response_bytes) +
                               " bytes (--backend-max-response-bytes, GRACE_BACKEND_MAX_RESPONSE_BYTES)" + tries);
    }
    if (a.curl == CURLE_OPERATION_TIMEDOUT && a.cut_by_deadline) {
      // The call's own deadline, not --backend-timeout-ms: nothing to retry.
      return DeadlineExceeded(where + " timed out at the call's deadline: " + a.curl_error + tries);
    } else if (a.curl == CURLE_OPERATION_TIMEDOUT) {
      last = DeadlineExceeded(where + " timed out: " + a.curl_error + tries);
      retry = true;
    } else if (a.curl != CURLE_OK) {
      last = Unavailable(where + " failed: " + a.curl_error + tries);
      retry = a.curl == CURLE_COULDNT_CONNECT || a.curl == CURLE_GOT_NOTHING || a.curl == CURLE_RECV_ERROR ||
              a.curl == CURLE_SEND_ERROR || a.curl == CURLE_PARTIAL_FILE;
    } else {
      const long s = a.response.status;
      LogBodyExcerpt(where, "HTTP " + std::to_string(s) + tries, a.response.body);
      const std::string m = where + " answered HTTP " + std::to_string(s) + tries + " (the body is in grace-llm's log)";
      if (s == 429) {
        last = ResourceExhausted(m);
      } else if (s >= 500) {
        last = Unavailable(m);
      } else if (s == 408) {
        last = DeadlineExceeded(m);
      } else if (s == 401 || s == 403) {
        last = Status(StatusCode::kPermissionDenied, m + " (check the API key: --api-key-env / --api-key-file)");
      } else {
        last = FailedPrecondition(m);
      }
      retry = Retriable(s);
      retry_after_s = a.retry_after_s;
    }
    if (!retry || attempt == attempts) break;
    const double cap = std::min<double>(options_.backoff_max_ms,
                                        options_.backoff_initial_ms * std::pow(2.0, attempt - 1));
    double wait_ms = std::uniform_real_distribution<double>(0.0, std::max(0.0, cap))(rng);
    if (retry_after_s >= 0) {
      if (retry_after_s * 1000 > options_.retry_after_max_ms) {
        last = last.WithContext("Retry-After " + std::to_string(static_cast<int>(retry_after_s)) +
                                " s is longer than the " + std::to_string(options_.retry_after_max_ms) +
                                " ms this client waits");
        break;
      }
      wait_ms = std::max(wait_ms, retry_after_s * 1000.0);
    }
    if (call.has_deadline() && wait_ms >= static_cast<double>(call.remaining().count())) {
      return last.WithContext("no retry: the call's deadline comes before the " +
                              std::to_string(static_cast<int>(wait_ms)) + " ms backoff ends");
    }
    spdlog::debug("{}; retrying in {:.0f} ms", last.ToString(), wait_ms);
    // In slices, so that a cancelled call stops waiting.
    const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(static_cast<int64_t>(wait_ms * 1000));
    for (auto now = std::chrono::steady_clock::now(); now < until && !call.cancelled();
         now = std::chrono::steady_clock::now()) {
      std::this_thread::sleep_for(std::min<std::chrono::steady_clock::duration>(
          until - now, kCancelPollInterval));
    }
  }
  return last;
}

}  // namespace grace::llm
