#include "services/llm/flags.h"

namespace grace::services::llm {

void AddLlmFlags(CLI::App& app, grace::llm::ScorerConfig& c, LlmServiceOptions& service) {
  auto& b = c.backend;
  app.add_option("--backend", b.kind, "sim | replay | openai-chat | openai-completions")
      ->envname("GRACE_BACKEND")
      ->check(CLI::IsMember({"sim", "replay", "openai-chat", "openai-completions"}))
      ->capture_default_str();
  app.add_option("--model-id", b.model_id,
                 "Backend model id, part of the cache key (default: sim:<preset>; replay: from the files; "
                 "required for openai-*)")
      ->envname("GRACE_MODEL_ID");
  app.add_option("--base-url", b.base_url, "OpenAI-compatible API base, e.g. http://127.0.0.1:8000 or https://api.openai.com/v1")
      ->envname("GRACE_BASE_URL");
  app.add_option("--api-key-env", b.api_key_env, "Environment variable holding the API key (never logged)")
      ->envname("GRACE_API_KEY_ENV")
      ->capture_default_str();
  app.add_option("--api-key-file", b.api_key_file, "File holding the API key (wins over --api-key-env)")
      ->envname("GRACE_API_KEY_FILE");
  app.add_option("--allow-insecure-http", b.allow_insecure_http,
                 "Send the API key over plain http:// to a host that is not loopback (refused otherwise)")
      ->envname("GRACE_ALLOW_INSECURE_HTTP")
      ->capture_default_str();
  app.add_option("--replay", b.replay_files,
                 "Replay file (repeatable): manners_db_{t5,davinci}_results.csv or JSONL "
                 "{\"scene_id\",\"action\",\"probs\":[5]} per line")
      ->envname("GRACE_REPLAY")
      ->delimiter(',');
  app.add_option("--sim-preset", b.sim_preset, "Simulated LLM preset: flan-t5-xxl, llama-3.1-8b, llama-3.1-70b, gpt-4o-mini, gpt-4o")
      ->envname("GRACE_SIM_PRESET")
      ->capture_default_str();
  app.add_option("--template", c.template_id,
                 "Prompt template id[@version]: zhang-flan-t5, zhang-davinci, manners-plus, chat-letter "
                 "(default: per backend)")
      ->envname("GRACE_TEMPLATE");
  app.add_option("--cache-l1-entries", c.l1_entries, "In-process LRU size in entries (0 disables L1)")
      ->envname("GRACE_CACHE_L1_ENTRIES")
      ->capture_default_str();
  app.add_option("--cache-l1-ttl", c.l1_ttl_seconds, "L1 entry lifetime in seconds (0 = no expiry)")
      ->envname("GRACE_CACHE_L1_TTL")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c.l2 = grace::llm::DefaultL2Spec();
  app.add_option("--cache-l2", c.l2, "none | sqlite:PATH | redis://[:PASSWORD@]HOST:PORT[/DB]")
      ->envname("GRACE_CACHE_L2")
      ->capture_default_str();
  app.add_option("--redis-password-file", c.redis_password_file,
                 "File whose first line is the Redis password (for a --cache-l2 redis:// without one)")
      ->envname("GRACE_REDIS_PASSWORD_FILE");
  app.add_option("--cache-l2-ttl", c.redis_ttl_seconds, "Lifetime of a Redis L2 entry in seconds (0 = none)")
      ->envname("GRACE_CACHE_L2_TTL")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--backend-timeout-ms", b.http.total_timeout_ms, "Per-attempt HTTP timeout")
      ->envname("GRACE_BACKEND_TIMEOUT_MS")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--backend-connect-timeout-ms", b.http.connect_timeout_ms, "HTTP connect timeout")
      ->envname("GRACE_BACKEND_CONNECT_TIMEOUT_MS")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--backend-max-concurrency", b.http.max_concurrency, "Backend requests in flight at most")
      ->envname("GRACE_BACKEND_MAX_CONCURRENCY")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--llm-qps", c.llm_qps,
                 "Backend queries per second across this process (0 = no limit); a query that cannot get a slot "
                 "before its deadline is RESOURCE_EXHAUSTED")
      ->envname("GRACE_LLM_QPS")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--backend-max-response-bytes", b.http.max_response_bytes,
                 "Largest backend HTTP answer body read; a longer one fails the call (FAILED_PRECONDITION)")
      ->envname("GRACE_BACKEND_MAX_RESPONSE_BYTES")
      ->check(CLI::Range(int64_t{1024}, int64_t{1} << 30))
      ->capture_default_str();
  app.add_option("--backend-retries", b.http.max_retries, "Retries on 429, 5xx and timeouts (exponential backoff, jitter)")
      ->envname("GRACE_BACKEND_RETRIES")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--backend-backoff-ms", b.http.backoff_initial_ms, "First retry's backoff cap (doubles per retry)")
      ->envname("GRACE_BACKEND_BACKOFF_MS")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--worker-threads", service.worker_threads,
                 "Threads for the work that may block (L2 lookups, backend HTTP); cache hits are answered without "
                 "them. Keep at least --backend-max-concurrency")
      ->envname("GRACE_WORKER_THREADS")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  app.add_option("--max-queued-calls", service.max_queued_calls,
                 "Calls that may wait for a worker thread; beyond, RESOURCE_EXHAUSTED at once")
      ->envname("GRACE_MAX_QUEUED_CALLS")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

}  // namespace grace::services::llm
