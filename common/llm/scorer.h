// The llm service's logic without gRPC: prompts -> cache -> backend ->
// letter distributions and expected scores; explanation labelling. The
// gRPC adapter (services/llm) only converts messages.
#pragma once

#include <chrono>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <prometheus/registry.h>

#include "common/core/schema.h"
#include "common/core/status.h"
#include "common/llm/backend.h"
#include "common/llm/call_context.h"
#include "common/llm/labeller.h"
#include "common/llm/prompt.h"
#include "common/llm/prompt_key_memo.h"
#include "common/llm/rate_limiter.h"
#include "common/llm/topk_cache.h"
#include "common/llm/worker_pool.h"

namespace grace::llm {

struct ScorerConfig {
  BackendConfig backend;
  std::string template_id;  // empty: the backend's default
  size_t l1_entries = 100000;
  int l1_ttl_seconds = 0;  // 0: no expiry
  // none | sqlite:PATH | redis://[:PASSWORD@]HOST:PORT[/DB]; DefaultL2Spec() when unset.
  std::string l2 = "";
  // A file holding the Redis password (first line), for a spec without one.
  std::string redis_password_file;
  int64_t redis_ttl_seconds = 30 * 24 * 3600;
  // Backend queries per second across the process (--llm-qps); 0 = no limit.
  double llm_qps = 0;
  int k = 5;
  // Scenes whose prompt cache keys are remembered (PromptKeyMemo): -1 =
  // l1_entries / 8, about the scenes whose answers L1 holds; 0 = off.
  int key_memo_scenes = -1;
};

// sqlite:$GRACE_CACHE_DIR/llm-cache.sqlite, else $XDG_CACHE_HOME/grace/...,
// else ~/.cache/grace/..., else /tmp/grace/llm-cache.sqlite.
std::string DefaultL2Spec();

struct ActionScore {
  core::Action action = core::Action::kUnspecified;
  // Letters A..E with the backend's summed logprob, most probable first.
  std::vector<TokenLogprob> letters;
  std::vector<double> probability;  // renormalised, same order as letters
  double expected_score = 0;
  AnswerTier tier = AnswerTier::kUnspecified;
};

struct ScoreOptions {
  // false: ActionScore.letters and .probability stay empty (callers that
  // want only expected_score and tier).
  bool top_k = true;
};

struct SceneScores {
  std::string scene_id;
  std::vector<ActionScore> scores;
};

// Largest batch accepted, in scenes x actions.
inline constexpr int64_t kMaxScoreItems = 100000;

// One Score call in two steps, so that a server answers what needs no
// blocking work on the thread that received the call and hands only the
// rest to threads that may block (LlmScorer::StartScore / FinishScore).
// Refers to the caller's scenes, which must outlive it (the actions are
// read in StartScore only).
class ScoreCall {
 public:
  // Every action has its answer (or the call failed in StartScore).
  bool complete() const { return misses_.empty(); }
  size_t misses() const { return misses_.size(); }
  std::vector<SceneScores>& results() { return results_; }

 private:
  friend class LlmScorer;
  // An action L1 did not answer: results_[scene].scores[slot].
  struct Miss {
    size_t scene;
    size_t slot;
    core::Action action;
    Prompt prompt;  // built only when the backend must be asked
    std::string cache_text;
    CacheKey key;
    bool has_prompt = false;
  };
  std::span<const core::Scene> scenes_;
  ScoreOptions options_;
  std::vector<SceneScores> results_;
  std::vector<Miss> misses_;
};

struct ModelDescription {
  std::string backend;
  std::string model_id;
  std::string template_key;
  bool simulated = false;
  int64_t loaded_at_unix_ms = 0;
  std::map<std::string, std::string> details;
};

class LlmScorer {
 public:
  // Opens the backend and the cache tiers; a bad flag or an unusable L2 is
  // an error here, at start, not on the first request.
  static StatusOr<std::unique_ptr<LlmScorer>> Create(const ScorerConfig& config,
                                                     std::shared_ptr<prometheus::Registry> registry = nullptr);
  // With a backend made elsewhere (tests).
  static StatusOr<std::unique_ptr<LlmScorer>> Create(const ScorerConfig& config, std::unique_ptr<Backend> backend,
                                                     std::shared_ptr<prometheus::Registry> registry = nullptr);

  // Each scene must already be valid (api::SceneFromProto). Empty
  // `actions` = every action of each scene (8 for MANNERS-DB scenes, 9 when
  // the scene has a robot). The first failure fails the call; its message
  // names scenes[i] and the action. Score = StartScore + FinishScore.
  StatusOr<std::vector<SceneScores>> Score(std::span<const core::Scene> scenes, std::span<const core::Action> actions,
                                           ScoreOptions options = {}, const CallContext& call = {},
                                           WorkerPool* pool = nullptr);
  // Checks the batch (at least one scene, at most kMaxScoreItems
  // scene-action pairs: INVALID_ARGUMENT) and answers every action that
  // needs no blocking work: L1 hits, and all of them when the backend
  // answers in memory with no L2 to consult (replay; sim without L2).
  StatusOr<ScoreCall> StartScore(std::span<const core::Scene> scenes, std::span<const core::Action> actions,
                                 ScoreOptions options = {});
  // Answers the rest (L2, then the backend, one query per key however many
  // calls ask), for `call`: stops at its deadline or cancellation. Up to
  // --backend-max-concurrency actions at once, on this thread and idle
  // threads of `pool` (null: threads started for this call).
  Status FinishScore(ScoreCall& score, const CallContext& call = {}, WorkerPool* pool = nullptr);

  // Free text -> 7 labels; empty text is INVALID_ARGUMENT.
  StatusOr<LabelResult> LabelExplanation(std::string_view text, const CallContext& call = {},
                                         WorkerPool* pool = nullptr);
  // Labels come from the keyword labeller: no backend, nothing blocks.
  bool labels_locally() const { return backend_->keyword_labeller(); }

  ModelDescription Describe() const;
  CacheCounters CacheStats() { return cache_->Counters(); }
  TopKCache& cache() { return *cache_; }
  Backend& backend() { return *backend_; }
  const PromptTemplate& prompt_template() const { return *template_; }
  bool simulated() const { return backend_->simulated(); }

 private:
  using Miss = ScoreCall::Miss;
  LlmScorer() = default;
  Status Answer(ScoreCall& score, Miss& miss, const CallContext& call);
  Status Fill(ScoreCall& score, const Miss& miss, const TopK& topk, AnswerTier tier);
  static std::string Where(const ScoreCall& score, const Miss& miss);
  // cache_text / known_key: already computed by the caller, or null.
  StatusOr<std::shared_ptr<const TopK>> Ask(const Prompt& prompt, std::string_view template_key, int choices,
                                            const core::Scene* scene, core::Action action, AnswerTier* tier,
                                            const CallContext& call, const std::string* cache_text = nullptr,
                                            const CacheKey* known_key = nullptr);
  // Backend queries one call may have in flight at once.
  size_t parallelism() const;
  // Whether answering a miss can block (L2 I/O, HTTP).
  bool misses_block() const;

  ScorerConfig config_;
  std::unique_ptr<Backend> backend_;
  std::unique_ptr<RateLimiter> qps_;
  const PromptTemplate* template_ = nullptr;
  std::string template_key_;
  std::unique_ptr<TopKCache> cache_;
  std::unique_ptr<PromptKeyMemo> key_memo_;
  std::shared_ptr<LlmMetrics> metrics_;
  int64_t loaded_at_unix_ms_ = 0;
};

}  // namespace grace::llm
