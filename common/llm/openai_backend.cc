// OpenAI-compatible backends (OpenAI, vLLM, llama.cpp server, Ollama).
#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "common/llm/backend.h"
#include "common/llm/openai_response.h"

namespace grace::llm {
namespace {

using nlohmann::json;

// Chat and question forms have nothing to fill in: drop a trailing "{}".
std::string WithoutPlaceholder(const std::string& text) {
  std::string t = text;
  if (t.size() >= kAnswerPlaceholder.size() && t.compare(t.size() - 2, 2, kAnswerPlaceholder) == 0) {
    t.resize(t.size() - 2);
    while (!t.empty() && t.back() == ' ') t.pop_back();
  }
  return t;
}

class OpenAiBackend final : public Backend {
 public:
  OpenAiBackend(BackendConfig config, bool chat, std::string api_key)
      : config_(std::move(config)), chat_(chat), http_(config_.http) {
    if (!api_key.empty()) auth_ = {"Authorization: Bearer " + api_key};
    url_ = EndpointUrl(config_.base_url, chat_ ? "chat/completions" : "completions");
  }

  std::string_view kind() const override { return chat_ ? "openai-chat" : "openai-completions"; }
  const std::string& model_id() const override { return config_.model_id; }
  std::string_view default_template() const override { return chat_ ? "chat-letter" : "zhang-davinci"; }
  std::map<std::string, std::string> Details() const override {
    return {{"base_url", config_.base_url},
            {"endpoint", url_},
            {"api_key", auth_.empty() ? "none" : "set"},
            {"max_concurrency", std::to_string(config_.http.max_concurrency)},
            {"timeout_ms", std::to_string(config_.http.total_timeout_ms)},
            {"retries", std::to_string(config_.http.max_retries)}};
  }

  StatusOr<TopK> Query(const BackendQuery& q) override {
    GRACE_ASSIGN_OR_RETURN(TopK topk, chat_                                 ? Chat(q)
                                      : q.form == PromptForm::kCompletion ? EchoMethod(q)
                                                                          : NextToken(q));
    auto letters = ReadLetters(topk, q.choices);
    if (!letters.ok()) return letters.status().WithContext("backend " + url_);
    return topk;
  }

 private:
  StatusOr<json> Post(const json& body, const CallContext& call) {
    GRACE_ASSIGN_OR_RETURN(HttpResponse r,
                           http_.PostJson(url_, body.dump(-1, ' ', false, json::error_handler_t::replace), auth_, call));
    return ParseOpenAiAnswer(r.content_type, r.body, url_);
  }

  StatusOr<TopK> Chat(const BackendQuery& q) {
    json messages = json::array();
    if (!q.prompt->system.empty()) messages.push_back({{"role", "system"}, {"content", q.prompt->system}});
    messages.push_back({{"role", "user"}, {"content", WithoutPlaceholder(q.prompt->text)}});
    json body{{"model", config_.model_id}, {"messages", messages}, {"max_tokens", 1},  {"temperature", 0},
              {"logprobs", true},         {"top_logprobs", 5},     {"n", 1}};
    GRACE_ASSIGN_OR_RETURN(const json j, Post(body, q.context()));
    return ChatTopK(j, url_);
  }

  StatusOr<TopK> NextToken(const BackendQuery& q) {
    std::string prompt = WithoutPlaceholder(q.prompt->text);
    if (!q.prompt->system.empty()) prompt = q.prompt->system + "\n\n" + prompt;
    json body{{"model", config_.model_id}, {"prompt", prompt}, {"max_tokens", 1}, {"temperature", 0}, {"logprobs", 5}};
    GRACE_ASSIGN_OR_RETURN(const json j, Post(body, q.context()));
    return NextTokenTopK(j, url_);
  }

  // The davinci method: the prompt with each letter in place of "{}", echoed
  // back with logprobs and no new tokens; the letter's logprob is the sum
  // over the tokens that cover it.
  StatusOr<TopK> EchoMethod(const BackendQuery& q) {
    const std::string& text = q.prompt->text;
    const size_t at = text.rfind(kAnswerPlaceholder);
    if (at == std::string::npos) return NextToken(q);
    TopK t;
    for (int c = 0; c < q.choices; ++c) {
      const std::string letter(1, static_cast<char>('A' + c));
      std::string prompt = text.substr(0, at) + letter + text.substr(at + kAnswerPlaceholder.size());
      if (!q.prompt->system.empty()) prompt = q.prompt->system + "\n\n" + prompt;
      const size_t letter_pos = prompt.size() - (text.size() - at - kAnswerPlaceholder.size()) - 1;
      json body{{"model", config_.model_id}, {"prompt", prompt}, {"max_tokens", 0},
                {"temperature", 0},          {"echo", true},     {"logprobs", 0}};
      GRACE_ASSIGN_OR_RETURN(const json j, Post(body, q.context()));
      GRACE_ASSIGN_OR_RETURN(const double sum, EchoLetterLogprob(j, letter_pos, prompt.size(), url_));
      t.tokens.push_back({letter, sum});
    }
    std::sort(t.tokens.begin(), t.tokens.end(), [](const auto& a, const auto& b) { return a.logprob > b.logprob; });
    return t;
  }

  BackendConfig config_;
  bool chat_;
  HttpClient http_;
  std::vector<std::string> auth_;
  std::string url_;
};

}  // namespace

std::string EndpointUrl(std::string_view base_url, std::string_view path) {
  std::string b(base_url);
  while (!b.empty() && b.back() == '/') b.pop_back();
  if (b.size() < 3 || b.compare(b.size() - 3, 3, "/v1") != 0) b += "/v1";
  return b + "/" + std::string(path);
}

StatusOr<std::string> ReadApiKey(const BackendConfig& config) {
  if (!config.api_key_file.empty()) {
    std::ifstream in(config.api_key_file);
    if (!in) return FailedPrecondition("cannot read the API key file " + config.api_key_file + " (--api-key-file)");
    std::stringstream ss;
    ss << in.rdbuf();
    std::string key = ss.str();
    while (!key.empty() && std::isspace(static_cast<unsigned char>(key.back()))) key.pop_back();
    size_t b = 0;
    while (b < key.size() && std::isspace(static_cast<unsigned char>(key[b]))) ++b;
    return key.substr(b);
  }
  if (!config.api_key_env.empty()) {
    if (const char* v = std::getenv(config.api_key_env.c_str())) return std::string(v);
  }
  return std::string();
}

static bool IsLoopbackHost(std::string_view host) {
  if (host == "localhost" || host == "::1" || host == "[::1]") return true;
  // 127.0.0.0/8, written as a dotted quad.
  if (!host.starts_with("127.")) return false;
  int dots = 0;
  for (char c : host) {
    if (c == '.') {
      ++dots;
    } else if (c < '0' || c > '9') {
      return false;
    }
  }
  return dots == 3;
}

Status CheckKeyTransport(std::string_view base_url) {
  if (!base_url.starts_with("http://")) return Status::Ok();
  std::string_view authority = base_url.substr(7);
  authority = authority.substr(0, authority.find_first_of("/?#"));
  if (const size_t at = authority.rfind('@'); at != std::string_view::npos) authority.remove_prefix(at + 1);
  std::string_view host = authority;
  if (host.starts_with('[')) {
    host = host.substr(0, host.find(']') + 1);
  } else if (const size_t colon = host.rfind(':'); colon != std::string_view::npos) {
    host = host.substr(0, colon);
  }
  if (IsLoopbackHost(host)) return Status::Ok();
  return FailedPrecondition("--base-url uses plain http:// to '" + std::string(host) +
                            "', which is not loopback: the API key (--api-key-env / --api-key-file) would cross the "
                            "network in clear text; use https://, or give --allow-insecure-http "
                            "(GRACE_ALLOW_INSECURE_HTTP=true) if the network is trusted");
}

StatusOr<std::unique_ptr<Backend>> MakeOpenAiBackend(const BackendConfig& config, bool chat) {
  const std::string kind = chat ? "openai-chat" : "openai-completions";
  if (config.base_url.empty()) {
    return FailedPrecondition("backend " + kind + " needs --base-url (e.g. http://127.0.0.1:8000 for vLLM)");
  }
  if (config.base_url.rfind("http://", 0) != 0 && config.base_url.rfind("https://", 0) != 0) {
    return InvalidArgument("--base-url '" + config.base_url + "' must start with http:// or https://");
  }
  if (config.model_id.empty()) return FailedPrecondition("backend " + kind + " needs --model-id (the served model)");
  GRACE_ASSIGN_OR_RETURN(std::string key, ReadApiKey(config));
  if (!key.empty() && !config.allow_insecure_http) GRACE_RETURN_IF_ERROR(CheckKeyTransport(config.base_url));
  return std::unique_ptr<Backend>(std::make_unique<OpenAiBackend>(config, chat, std::move(key)));
}

}  // namespace grace::llm
