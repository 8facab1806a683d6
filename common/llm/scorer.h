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
#include "common/llm/labeller.h"
#include "common/llm/prompt.h"
#include "common/llm/prompt_key_memo.h"
#include "common/llm/topk_cache.h"

namespace grace::llm {

struct ScorerConfig {
  BackendConfig backend;
  std::string template_id;  // empty: the backend's default
  size_t l1_entries = 100000;
  int l1_ttl_seconds = 0;  // 0: no expiry
  // none | sqlite:PATH | redis://HOST:PORT[/DB]; DefaultL2Spec() when unset.
  std::string l2 = "";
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

  // Scenes must already be validated. Empty `actions` = every action of
  // each scene (8 for MANNERS-DB scenes, 9 when the scene has a robot). The
  // first failure fails the call; its message names scenes[i] and the action.
  StatusOr<std::vector<SceneScores>> Score(std::span<const core::Scene> scenes, std::span<const core::Action> actions,
                                           ScoreOptions options = {});

  // Free text -> 7 labels; empty text is INVALID_ARGUMENT.
  StatusOr<LabelResult> LabelExplanation(std::string_view text);

  ModelDescription Describe() const;
  CacheCounters CacheStats() { return cache_->Counters(); }
  TopKCache& cache() { return *cache_; }
  Backend& backend() { return *backend_; }
  const PromptTemplate& prompt_template() const { return *template_; }
  bool simulated() const { return backend_->simulated(); }

 private:
  LlmScorer() = default;
  struct Item;
  Status Answer(Item& item, bool top_k);
  Status Fill(Item& item, const TopK& topk, AnswerTier tier, bool top_k);
  static std::string Where(const Item& item);
  // cache_text / known_key: already computed by the caller, or null.
  StatusOr<std::shared_ptr<const TopK>> Ask(const Prompt& prompt, std::string_view template_key, int choices,
                                            const core::Scene* scene, core::Action action, AnswerTier* tier,
                                            const std::string* cache_text = nullptr,
                                            const CacheKey* known_key = nullptr);
  // Runs fn(i) for i in [0, n), up to max_parallel at once.
  Status RunParallel(size_t n, const std::function<Status(size_t)>& fn);

  ScorerConfig config_;
  std::unique_ptr<Backend> backend_;
  const PromptTemplate* template_ = nullptr;
  std::string template_key_;
  std::unique_ptr<TopKCache> cache_;
  std::unique_ptr<PromptKeyMemo> key_memo_;
  std::shared_ptr<LlmMetrics> metrics_;
  int64_t loaded_at_unix_ms_ = 0;
};

}  // namespace grace::llm
