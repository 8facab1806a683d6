// LLM backends behind one interface, chosen by config:
//   openai-chat         POST /v1/chat/completions, logprobs + top_logprobs
//   openai-completions  POST /v1/completions, the davinci method (echo) or
//                       next-token top logprobs
//   replay              precomputed probabilities (MANNERS-DB result files,
//                       the project's JSONL)
//   sim                 the twin's simulated LLM (SYNTHETIC; demos, load tests)
#pragma once

#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/core/explanation.h"
#include "common/core/schema.h"
#include "common/core/status.h"
#include "common/llm/call_context.h"
#include "common/llm/http_client.h"
#include "common/llm/prompt.h"
#include "common/llm/topk.h"

namespace grace::llm {

struct BackendQuery {
  const Prompt* prompt = nullptr;
  PromptForm form = PromptForm::kQuestion;
  int choices = kScoreLetters;  // answer letters A, B, ...
  // For backends that look answers up instead of asking (replay, sim).
  const core::Scene* scene = nullptr;
  core::Action action = core::Action::kUnspecified;
  // The call this query is for (deadline, cancellation); null: none.
  const CallContext* call = nullptr;

  const CallContext& context() const {
    static const CallContext kNoCall;
    return call ? *call : kNoCall;
  }
};

class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string_view kind() const = 0;
  virtual const std::string& model_id() const = 0;
  // Answers do not come from a language model (sim, or a replay of
  // synthetic files); every response says so.
  virtual bool simulated() const { return false; }
  // Whether answers depend only on the prompt, so caching them by prompt is
  // sound. Replay answers are keyed by scene (MANNERS-DB has identical
  // prompts with different davinci answers), so replay is not cached.
  virtual bool cacheable() const { return true; }
  // The template to use when none is configured.
  virtual std::string_view default_template() const = 0;
  // Labels explanations without asking a model (sim's keyword labeller).
  virtual bool keyword_labeller() const { return false; }
  // Query is a computation in memory that never blocks (sim, replay): a
  // server may answer on the thread that received the call.
  virtual bool answers_locally() const { return false; }
  // The top-k answer. Must fail (never return) an answer without any of the
  // query's letters, so that no failed answer is cached.
  virtual StatusOr<TopK> Query(const BackendQuery& query) = 0;
  // Configuration for GetModelInfo; never secrets.
  virtual std::map<std::string, std::string> Details() const { return {}; }
};

struct BackendConfig {
  std::string kind = "sim";  // sim | replay | openai-chat | openai-completions
  std::string model_id;      // default: per backend (sim:<preset>, replay: from the files)
  std::string base_url;      // http://127.0.0.1:8000 or https://api.openai.com/v1
  std::string api_key_env = "OPENAI_API_KEY";
  std::string api_key_file;
  // An API key over plain http:// to a host other than loopback is refused
  // unless this is set (--allow-insecure-http): it would cross the network
  // in clear text.
  bool allow_insecure_http = false;
  std::vector<std::string> replay_files;
  std::string sim_preset = "gpt-4o";
  HttpOptions http;
};

// The backend config.kind names (backend.cc).
StatusOr<std::unique_ptr<Backend>> MakeBackend(const BackendConfig& config);

// Each backend, in its own file (openai_backend.cc, replay_backend.cc,
// sim_backend.cc).
StatusOr<std::unique_ptr<Backend>> MakeOpenAiBackend(const BackendConfig& config, bool chat);
StatusOr<std::unique_ptr<Backend>> MakeReplayBackend(const BackendConfig& config);
StatusOr<std::unique_ptr<Backend>> MakeSimBackend(const BackendConfig& config);

// Reads the API key: the file (trimmed) when given, else the environment
// variable; neither set is fine (local servers need no key). A named file
// that cannot be read is FAILED_PRECONDITION.
StatusOr<std::string> ReadApiKey(const BackendConfig& config);

// OK unless base_url is plain http:// to a host that is not loopback
// (localhost, 127.0.0.0/8, ::1): FAILED_PRECONDITION naming --base-url and
// --allow-insecure-http. Checked when an API key is set.
Status CheckKeyTransport(std::string_view base_url);

// The endpoint URL for base ("http://h:1" or "http://h:1/v1") and path
// ("chat/completions").
std::string EndpointUrl(std::string_view base_url, std::string_view path);

}  // namespace grace::llm
