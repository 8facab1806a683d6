#include "common/llm/scorer.h"

#include "common/store/store_spec.h"

#include <fstream>

#include <algorithm>
#include <cstdlib>
#include <numeric>

#include <spdlog/spdlog.h>

namespace grace::llm {
namespace {

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

constexpr size_t kMaxExplanationChars = 4000;

}  // namespace

std::string DefaultL2Spec() {
  std::string dir;
  if (const char* d = std::getenv("GRACE_CACHE_DIR"); d && *d) {
    dir = d;
  } else if (const char* x = std::getenv("XDG_CACHE_HOME"); x && *x) {
    dir = std::string(x) + "/grace";
  } else if (const char* h = std::getenv("HOME"); h && *h) {
    dir = std::string(h) + "/.cache/grace";
  } else {
    dir = "/tmp/grace";
  }
  return "sqlite:" + dir + "/llm-cache.sqlite";
}

StatusOr<std::unique_ptr<LlmScorer>> LlmScorer::Create(const ScorerConfig& config,
                                                       std::shared_ptr<prometheus::Registry> registry) {
  GRACE_ASSIGN_OR_RETURN(auto backend, MakeBackend(config.backend));
  return Create(config, std::move(backend), std::move(registry));
}

StatusOr<std::unique_ptr<LlmScorer>> LlmScorer::Create(const ScorerConfig& config, std::unique_ptr<Backend> backend,
                                                       std::shared_ptr<prometheus::Registry> registry) {
  std::unique_ptr<LlmScorer> s(new LlmScorer());
  s->config_ = config;
  if (s->config_.k < 1 || s->config_.k > 20) return InvalidArgument("k must be in 1..20");
  s->backend_ = std::move(backend);
  s->qps_ = std::make_unique<RateLimiter>(config.llm_qps, std::max(1, static_cast<int>(config.llm_qps)));
  auto tmpl = FindPromptTemplate(config.template_id.empty() ? s->backend_->default_template() : config.template_id);
  if (!tmpl.ok()) return tmpl.status().WithContext("--template");
  s->template_ = *tmpl;
  s->template_key_ = s->template_->Key();
  L2Options l2_options;
  l2_options.redis_ttl_seconds = config.redis_ttl_seconds;
  if (!config.redis_password_file.empty()) {
    GRACE_ASSIGN_OR_RETURN(l2_options.redis_password,
                           store::ReadPasswordFile(config.redis_password_file, "--redis-password-file"));
  }
  GRACE_ASSIGN_OR_RETURN(auto l2, OpenL2Cache(config.l2.empty() ? DefaultL2Spec() : config.l2, l2_options));
  s->metrics_ = std::make_shared<LlmMetrics>(std::move(registry), std::string(s->backend_->kind()));
  s->cache_ = std::make_unique<TopKCache>(config.l1_entries, std::chrono::seconds(config.l1_ttl_seconds),
                                          std::move(l2), s->metrics_);
  s->key_memo_ = std::make_unique<PromptKeyMemo>(
      config.key_memo_scenes < 0 ? (config.l1_entries + 7) / 8 : static_cast<size_t>(config.key_memo_scenes));
  s->loaded_at_unix_ms_ = NowUnixMs();
  return s;
}

StatusOr<std::shared_ptr<const TopK>> LlmScorer::Ask(const Prompt& prompt, std::string_view template_key,
                                                     int choices, const core::Scene* scene, core::Action action,
                                                     AnswerTier* tier, const CallContext& call,
                                                     const std::string* cache_text, const CacheKey* known_key) {
  BackendQuery q{&prompt, template_ == nullptr ? PromptForm::kQuestion : template_->form, choices, scene, action, &call};
  if (template_key != template_key_) q.form = PromptForm::kCompletion;  // label prompts end in "{}"
  auto query = [&]() -> StatusOr<TopK> {
    GRACE_RETURN_IF_ERROR(qps_->Acquire(call));
    const auto start = std::chrono::steady_clock::now();
    StatusOr<TopK> r = backend_->Query(q);
    metrics_->BackendRequest(r.status().code(),
                             std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    return r;
  };
  if (!backend_->cacheable()) {
    GRACE_ASSIGN_OR_RETURN(TopK answer, query());
    *tier = AnswerTier::kBackend;
    return std::make_shared<const TopK>(std::move(answer));
  }
  const std::string own_text = cache_text ? std::string() : prompt.CacheText();
  CacheSubject subject{backend_->model_id(), template_key, cache_text ? *cache_text : own_text,
                       choices == kScoreLetters ? config_.k : choices};
  const CacheKey key = known_key ? *known_key : subject.Key();
  GRACE_ASSIGN_OR_RETURN(CachedAnswer got, cache_->GetOrCompute(subject, key, query, call));
  *tier = got.tier;
  return got.topk;
}

Status LlmScorer::Answer(ScoreCall& score, Miss& miss, const CallContext& call) {
  const core::Scene& scene = score.scenes_[miss.scene];
  if (Status s = call.Check("before asking about " + Where(score, miss)); !s.ok()) return s;
  // Replay (the one backend that is not cached) answers by scene id and
  // action: it needs no prompt text.
  if (!miss.has_prompt && backend_->cacheable()) {
    miss.prompt = template_->Build(scene, miss.action);
    miss.cache_text = miss.prompt.CacheText();
    miss.has_prompt = true;
  }
  AnswerTier tier = AnswerTier::kUnspecified;
  auto topk = Ask(miss.prompt, template_key_, kScoreLetters, &scene, miss.action, &tier, call,
                  backend_->cacheable() ? &miss.cache_text : nullptr, backend_->cacheable() ? &miss.key : nullptr);
  if (!topk.ok()) return topk.status().WithContext(Where(score, miss));
  return Fill(score, miss, **topk, tier);
}

std::string LlmScorer::Where(const ScoreCall& score, const Miss& miss) {
  return "scenes[" + std::to_string(miss.scene) + "] ('" + score.scenes_[miss.scene].id + "') action " +
         std::string(core::ActionKey(miss.action));
}

Status LlmScorer::Fill(ScoreCall& score, const Miss& miss, const TopK& topk, AnswerTier tier) {
  auto letters = ReadLetters(topk, kScoreLetters);
  if (!letters.ok()) return letters.status().WithContext(Where(score, miss));
  ActionScore& out = score.results_[miss.scene].scores[miss.slot];
  out.action = miss.action;
  out.tier = tier;
  out.expected_score = letters->Expected();
  out.letters.clear();
  out.probability.clear();
  if (!score.options_.top_k) return Status::Ok();
  std::array<int, kScoreLetters> order;
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return letters->probability[a] > letters->probability[b]; });
  for (int j : order) {
    if (letters->probability[j] <= 0) continue;
    out.letters.push_back({std::string(1, static_cast<char>('A' + j)), letters->logprob[j]});
    out.probability.push_back(letters->probability[j]);
  }
  return Status::Ok();
}

size_t LlmScorer::parallelism() const {
  // A local computation (sim, replay): threads would only cost.
  if (backend_->answers_locally()) return 1;
  return static_cast<size_t>(std::max(1, config_.backend.http.max_concurrency));
}

bool LlmScorer::misses_block() const {
  return !backend_->answers_locally() || (backend_->cacheable() && cache_->l2() != nullptr);
}

StatusOr<std::vector<SceneScores>> LlmScorer::Score(std::span<const core::Scene> scenes,
                                                    std::span<const core::Action> actions, ScoreOptions options,
                                                    const CallContext& call, WorkerPool* pool) {
  GRACE_ASSIGN_OR_RETURN(ScoreCall score, StartScore(scenes, actions, options));
  if (!score.complete()) GRACE_RETURN_IF_ERROR(FinishScore(score, call, pool));
  return std::move(score.results_);
}

StatusOr<ScoreCall> LlmScorer::StartScore(std::span<const core::Scene> scenes, std::span<const core::Action> actions,
                                          ScoreOptions options) {
  if (scenes.empty()) return InvalidArgument("scenes is empty; give at least one scene to score");
  int64_t items = 0;
  for (const core::Scene& scene : scenes) {
    items += actions.empty() ? core::ActionSlotCount(core::KindOf(scene)) : static_cast<int64_t>(actions.size());
  }
  if (items > kMaxScoreItems) {
    return InvalidArgument("request has " + std::to_string(items) + " scene-action pairs, at most " +
                           std::to_string(kMaxScoreItems) + " per call; split the batch");
  }
  ScoreCall score;
  score.scenes_ = scenes;
  score.options_ = options;
  score.results_.resize(scenes.size());
  int64_t l1_hits = 0;
  const bool cacheable = backend_->cacheable();
  for (size_t i = 0; i < scenes.size(); ++i) {
    const core::Scene& scene = scenes[i];
    SceneScores& result = score.results_[i];
    result.scene_id = scene.id;
    std::vector<core::Action> scene_actions;
    if (actions.empty()) {
      scene_actions = core::SceneActions(core::KindOf(scene), scene.using_circle());
    } else {
      scene_actions.assign(actions.begin(), actions.end());
    }
    result.scores.resize(scene_actions.size());
    // Cache hits are answered here; only misses are left for FinishScore.
    ScenePromptKeys keys = cacheable ? key_memo_->Find(scene) : ScenePromptKeys{};
    bool learned = false;
    for (size_t a = 0; a < scene_actions.size(); ++a) {
      Miss miss{i, a, scene_actions[a], {}, {}, {}, false};
      if (cacheable) {
        if (keys.Has(miss.action)) {
          miss.key = keys.Get(miss.action);
        } else {
          miss.prompt = template_->Build(scene, miss.action);
          miss.cache_text = miss.prompt.CacheText();
          miss.has_prompt = true;
          miss.key = MakeCacheKey(backend_->model_id(), template_key_, miss.cache_text, config_.k);
          keys.Set(miss.action, miss.key);
          learned = true;
        }
        if (auto hit = cache_->PeekL1Uncounted(miss.key)) {
          ++l1_hits;
          Status filled = Fill(score, miss, *hit, AnswerTier::kL1);
          if (!filled.ok()) {
            cache_->CountL1Hits(l1_hits);
            return filled;
          }
          continue;
        }
      }
      score.misses_.push_back(std::move(miss));
    }
    if (learned) key_memo_->Remember(scene, keys);
  }
  cache_->CountL1Hits(l1_hits);
  // Nothing that could block stands between the misses and their answers.
  if (!score.complete() && !misses_block()) GRACE_RETURN_IF_ERROR(FinishScore(score));
  return score;
}

Status LlmScorer::FinishScore(ScoreCall& score, const CallContext& call, WorkerPool* pool) {
  GRACE_RETURN_IF_ERROR(ParallelFor(pool, score.misses_.size(), parallelism(),
                                    [&](size_t m) { return Answer(score, score.misses_[m], call); }));
  score.misses_.clear();
  return Status::Ok();
}

StatusOr<LabelResult> LlmScorer::LabelExplanation(std::string_view text, const CallContext& call, WorkerPool* pool) {
  if (text.find_first_not_of(" \t\r\n") == std::string_view::npos) {
    return InvalidArgument("text is empty; give the explanation to label");
  }
  if (text.size() > kMaxExplanationChars) {
    return InvalidArgument("text has " + std::to_string(text.size()) + " characters, at most " +
                           std::to_string(kMaxExplanationChars) + " are labelled");
  }
  if (backend_->keyword_labeller()) return KeywordLabels(text);
  LabelResult result;
  GRACE_RETURN_IF_ERROR(ParallelFor(pool, core::kCategoryCount, parallelism(), [&](size_t c) -> Status {
    const auto category = static_cast<core::Category>(c);
    const Prompt prompt = LabelPrompt(category, text);
    AnswerTier tier;
    auto topk = Ask(prompt, kLabelTemplateKey, kLabelLetters, nullptr, core::Action::kUnspecified, &tier, call);
    const std::string where = "labelling " + std::string(core::Categories()[c].key);
    if (!topk.ok()) return topk.status().WithContext(where);
    auto letters = ReadLetters(**topk, kLabelLetters);
    if (!letters.ok()) return letters.status().WithContext(where);
    SetLabel(result, category, {letters->probability[0], letters->probability[1], letters->probability[2]});
    return Status::Ok();
  }));
  return result;
}

ModelDescription LlmScorer::Describe() const {
  ModelDescription d;
  d.backend = std::string(backend_->kind());
  d.model_id = backend_->model_id();
  d.template_key = template_key_;
  d.simulated = backend_->simulated();
  d.loaded_at_unix_ms = loaded_at_unix_ms_;
  d.details = backend_->Details();
  d.details["backend"] = d.backend;
  d.details["template"] = template_key_;
  d.details["cacheable"] = backend_->cacheable() ? "true" : "false";
  d.details["simulated"] = d.simulated ? "true" : "false";
  d.details["k"] = std::to_string(config_.k);
  d.details["cache_l1_entries"] = std::to_string(config_.l1_entries);
  if (auto* l2 = cache_->l2()) {
    d.details["cache_l2"] = std::string(l2->kind()) + ":" + l2->location();
  } else {
    d.details["cache_l2"] = "none";
  }
  return d;
}

}  // namespace grace::llm
