// An OpenAI-compatible HTTP server for tests, on cpp-httplib, loopback
// only. It serves /v1/chat/completions and /v1/completions (next-token top
// logprobs and the davinci echo method) with letter probabilities from a
// table, and can misbehave on purpose: slow answers, 429 with Retry-After,
// 500, malformed JSON, no logprobs, the wrong content type, or answers with
// no letter at all. A slow answer watches its connection: when the client
// closes it (a timeout, a cancelled call), the server notes how long after
// the request that was and stops waiting.
#pragma once

#include <array>
#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace httplib {
class Server;
}

namespace grace::testing {

class FakeOpenAiServer {
 public:
  enum class Mode {
    kOk,
    kSlow,             // waits slow_ms (or until the client hangs up), then answers normally
    kTooManyRequests,  // 429 with Retry-After: retry_after
    kServerError,      // 500
    kMalformedJson,    // 200, application/json, not JSON
    kNoLogprobs,       // 200, an answer without logprobs
    kWrongContentType, // 200, text/html
    kNoLetters,        // 200, top logprobs without any answer letter
    kHugeBody,         // 200, application/json, a 2 MiB body
  };

  FakeOpenAiServer();
  ~FakeOpenAiServer();

  // Binds 127.0.0.1 on a free port and serves on a thread.
  int Start();
  void Stop();
  int port() const { return port_; }
  std::string base_url() const { return "http://127.0.0.1:" + std::to_string(port_); }

  // The next `times` requests (-1: all) get `mode`; then kOk again.
  void SetMode(Mode mode, int times = -1);
  void set_slow_ms(int ms) { slow_ms_ = ms; }
  void set_retry_after(std::string value) {
    std::lock_guard lock(mu_);
    retry_after_ = std::move(value);
  }
  // The probabilities of A..E answered for prompts containing `needle`
  // (the first entry set that matches); other prompts get a distribution chosen by a
  // hash of the prompt from a fixed table.
  void SetAnswer(std::string needle, std::array<double, 5> probs);
  // What the table answers for this prompt.
  std::array<double, 5> AnswerFor(const std::string& prompt) const;

  int requests() const { return requests_.load(); }
  // Slow requests whose client closed the connection before the answer,
  // and how long after its arrival the last of them saw it (-1: none yet).
  int abandoned() const { return abandoned_.load(); }
  int last_abandoned_after_ms() const { return last_abandoned_after_ms_.load(); }
  int max_in_flight() const { return max_in_flight_.load(); }
  // Distinct client ports seen: connections opened.
  int connections() const;
  std::string last_authorization() const;

 private:
  void Handle(const std::string& path, const std::string& body, const std::string& auth, int local_port,
              int remote_port, int* status, std::string* content_type, std::string* out, std::string* retry_after);
  // Sleeps slow_ms unless the client closes the connection first.
  void SlowAnswer(int local_port, int remote_port);

  std::unique_ptr<httplib::Server> server_;
  std::thread thread_;
  int port_ = 0;
  mutable std::mutex mu_;
  Mode mode_ = Mode::kOk;
  int mode_times_ = -1;
  std::atomic<int> slow_ms_{500};
  std::string retry_after_ = "1";
  std::vector<std::pair<std::string, std::array<double, 5>>> table_;  // first match wins
  std::set<int> client_ports_;
  std::string last_auth_;
  std::atomic<int> requests_{0};
  std::atomic<int> in_flight_{0};
  std::atomic<int> max_in_flight_{0};
  std::atomic<int> abandoned_{0};
  std::atomic<int> last_abandoned_after_ms_{-1};
  std::atomic<bool> stopping_{false};
};

}  // namespace grace::testing
