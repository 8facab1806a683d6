#include "tests/services/llm/fake_openai_server.h"

#include <httplib.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>

#include <nlohmann/json.hpp>

namespace grace::testing {
namespace {

using nlohmann::json;

constexpr std::array<std::array<double, 5>, 6> kDefaultAnswers{{
    {0.05, 0.10, 0.20, 0.40, 0.20},
    {0.50, 0.25, 0.10, 0.05, 0.05},
    {0.10, 0.20, 0.40, 0.20, 0.05},
    {0.02, 0.03, 0.15, 0.30, 0.45},
    {0.30, 0.30, 0.20, 0.10, 0.05},
    {0.15, 0.15, 0.30, 0.25, 0.10},
}};

// The token forms real servers use for a letter, mixed on purpose.
std::string TokenForm(int letter) {
  static const char* forms[] = {"%c", " %c", "%c.", " %c", "%c"};
  char buf[8];
  std::snprintf(buf, sizeof buf, forms[letter % 5], 'A' + letter);
  return buf;
}

int PortOf(const sockaddr_storage& a) {
  if (a.ss_family == AF_INET) return ntohs(reinterpret_cast<const sockaddr_in&>(a).sin_port);
  if (a.ss_family == AF_INET6) return ntohs(reinterpret_cast<const sockaddr_in6&>(a).sin6_port);
  return -1;
}

// The accepted socket of a request, found by its two ports: cpp-httplib
// 0.11 does not give handlers their socket. -1 when not found.
int FindSocket(int local_port, int remote_port) {
  std::error_code ec;
  for (std::filesystem::directory_iterator it("/proc/self/fd", ec), end; !ec && it != end; it.increment(ec)) {
    const int fd = std::atoi(it->path().filename().c_str());
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    if (getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0 || PortOf(a) != local_port) continue;
    len = sizeof a;
    if (getpeername(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0 && PortOf(a) == remote_port) return fd;
  }
  return -1;
}

// The client has closed its end (FIN or reset). While a request waits for
// its answer the client sends nothing else, so any end of stream means it
// went away.
bool PeerClosed(int fd) {
  char c;
  const ssize_t n = recv(fd, &c, 1, MSG_PEEK | MSG_DONTWAIT);
  return n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR);
}

}  // namespace

FakeOpenAiServer::FakeOpenAiServer() : server_(std::make_unique<httplib::Server>()) {}

FakeOpenAiServer::~FakeOpenAiServer() { Stop(); }

int FakeOpenAiServer::Start() {
  server_->set_keep_alive_max_count(1000);
  // Without it Nagle holds the body until the delayed ACK: 40 ms a request.
  server_->set_tcp_nodelay(true);
  server_->set_keep_alive_timeout(30);
  auto handler = [this](const httplib::Request& req, httplib::Response& res) {
    int status = 200;
    std::string content_type = "application/json", body, retry_after;
    Handle(req.path, req.body, req.get_header_value("Authorization"), req.local_port, req.remote_port, &status,
           &content_type, &body, &retry_after);
    res.status = status;
    if (!retry_after.empty()) res.set_header("Retry-After", retry_after);
    res.set_content(body, content_type.c_str());
  };
  server_->Post("/v1/chat/completions", handler);
  server_->Post("/v1/completions", handler);
  port_ = server_->bind_to_any_port("127.0.0.1");
  thread_ = std::thread([this] { server_->listen_after_bind(); });
  while (!server_->is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return port_;
}

void FakeOpenAiServer::Stop() {
  if (thread_.joinable()) {
    stopping_ = true;
    server_->stop();
    thread_.join();
  }
}

void FakeOpenAiServer::SetMode(Mode mode, int times) {
  std::lock_guard lock(mu_);
  mode_ = mode;
  mode_times_ = times;
}

void FakeOpenAiServer::SetAnswer(std::string needle, std::array<double, 5> probs) {
  std::lock_guard lock(mu_);
  table_.emplace_back(std::move(needle), probs);
}

std::array<double, 5> FakeOpenAiServer::AnswerFor(const std::string& prompt) const {
  {
    std::lock_guard lock(mu_);
    for (const auto& [needle, probs] : table_) {
      if (prompt.find(needle) != std::string::npos) return probs;
    }
  }
  return kDefaultAnswers[std::hash<std::string>{}(prompt) % kDefaultAnswers.size()];
}

int FakeOpenAiServer::connections() const {
  std::lock_guard lock(mu_);
  return static_cast<int>(client_ports_.size());
}

std::string FakeOpenAiServer::last_authorization() const {
  std::lock_guard lock(mu_);
  return last_auth_;
}

void FakeOpenAiServer::SlowAnswer(int local_port, int remote_port) {
  const auto start = std::chrono::steady_clock::now();
  const auto until = start + std::chrono::milliseconds(slow_ms_.load());
  const int fd = FindSocket(local_port, remote_port);
  while (std::chrono::steady_clock::now() < until && !stopping_) {
    if (fd >= 0 && PeerClosed(fd)) {
      ++abandoned_;
      last_abandoned_after_ms_ = static_cast<int>(
          std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - start).count());
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

void FakeOpenAiServer::Handle(const std::string& path, const std::string& body, const std::string& auth,
                              int local_port, int remote_port, int* status, std::string* content_type, std::string* out,
                              std::string* retry_after) {
  const int now = ++in_flight_;
  int seen = max_in_flight_.load();
  while (now > seen && !max_in_flight_.compare_exchange_weak(seen, now)) {
  }
  ++requests_;
  Mode mode;
  {
    std::lock_guard lock(mu_);
    client_ports_.insert(remote_port);
    last_auth_ = auth;
    mode = mode_;
    if (mode_times_ > 0 && --mode_times_ == 0) mode_ = Mode::kOk;
    *retry_after = mode == Mode::kTooManyRequests ? retry_after_ : "";
  }
  struct Done {
    std::atomic<int>& n;
    ~Done() { --n; }
  } done{in_flight_};

  switch (mode) {
    case Mode::kSlow:
      SlowAnswer(local_port, remote_port);
      break;
    case Mode::kTooManyRequests:
      *status = 429;
      *out = R"({"error":{"message":"rate limited","type":"rate_limit"}})";
      return;
    case Mode::kServerError:
      *status = 500;
      *out = R"({"error":{"message":"internal error"}})";
      return;
    case Mode::kMalformedJson:
      *out = R"({"choices": [ {"message": )";
      return;
    case Mode::kWrongContentType:
      *content_type = "text/html";
      *out = "<html><body>Welcome to nginx!</body></html>";
      return;
    case Mode::kHugeBody:
      *out = "{\"padding\": \"" + std::string(size_t{2} << 20, 'x') + "\"}";
      return;
    default:
      break;
  }
  json req = json::parse(body, nullptr, false);
  if (req.is_discarded()) {
    *status = 400;
    *out = R"({"error":{"message":"bad request body"}})";
    return;
  }
  const bool chat = path == "/v1/chat/completions";
  std::string prompt;
  if (chat) {
    for (const auto& m : req["messages"]) prompt += m["content"].get<std::string>() + "\n";
  } else {
    prompt = req["prompt"].get<std::string>();
  }
  if (mode == Mode::kNoLogprobs) {
    json choice = chat ? json{{"index", 0}, {"message", {{"role", "assistant"}, {"content", "C"}}}}
                       : json{{"index", 0}, {"text", " C"}};
    *out = json{{"object", chat ? "chat.completion" : "text_completion"}, {"choices", {choice}}}.dump();
    return;
  }
  const bool echo = !chat && req.value("echo", false);
  if (echo) {
    // Which letter was filled in: the prompt's last non-space character.
    const size_t at = prompt.find_last_not_of(" \n");
    const int letter = prompt[at] - 'A';
    const auto probs = AnswerFor(prompt.substr(0, at));
    json tokens = json::array({prompt.substr(0, at), std::string(" ") + prompt[at]});
    json lps = json::array({nullptr, letter >= 0 && letter < 5 ? std::log(probs[letter]) : -20.0});
    json offsets = json::array({0, static_cast<int>(at) - 1});
    json choice{{"index", 0},
                {"text", prompt},
                {"logprobs", {{"tokens", tokens}, {"token_logprobs", lps}, {"text_offset", offsets}}}};
    *out = json{{"object", "text_completion"}, {"choices", {choice}}}.dump();
    return;
  }
  const auto probs = AnswerFor(prompt);
  int best = 0;
  for (int j = 1; j < 5; ++j) {
    if (probs[j] > probs[best]) best = j;
  }
  json top = json::array();
  json top_map = json::object();
  if (mode == Mode::kNoLetters) {
    top.push_back({{"token", "The"}, {"logprob", -0.1}});
    top.push_back({{"token", "I"}, {"logprob", -2.5}});
    top_map["The"] = -0.1;
    top_map["I"] = -2.5;
  } else {
    for (int j = 0; j < 5; ++j) {
      top.push_back({{"token", TokenForm(j)}, {"logprob", std::log(probs[j])}});
      top_map[TokenForm(j)] = std::log(probs[j]);
    }
  }
  const std::string answer = mode == Mode::kNoLetters ? "The" : std::string(1, 'A' + best);
  json choice;
  if (chat) {
    choice = {{"index", 0},
              {"message", {{"role", "assistant"}, {"content", answer}}},
              {"logprobs", {{"content", {{{"token", answer}, {"logprob", top[0]["logprob"]}, {"top_logprobs", top}}}}}},
              {"finish_reason", "length"}};
  } else {
    choice = {{"index", 0}, {"text", answer}, {"logprobs", {{"top_logprobs", {top_map}}}}};
  }
  *out = json{{"object", chat ? "chat.completion" : "text_completion"}, {"model", req.value("model", "")},
              {"choices", {choice}}}
             .dump();
}

}  // namespace grace::testing
