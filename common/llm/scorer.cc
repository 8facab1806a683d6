#include "common/llm/scorer.h"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <numeric>
#include <thread>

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

struct LlmScorer::Item {
  size_t scene_index;
  const core::Scene* scene;
  core::Action action;
  ActionScore* out;
  Prompt prompt;  // built only when the backend must be asked
  std::string cache_text;
  CacheKey key;
  bool has_prompt = false;
};

StatusOr<std::unique_ptr<LlmScorer>> LlmScorer::Create(const ScorerConfig& config,
                                                       std::shared_ptr<prometheus::Registry> registry) {
  auto backend = MakeBackend(config.backend);
  if (!backend.ok()) return backend.status();
  return Create(config, std::move(*backend), std::move(registry));
}

StatusOr<std::unique_ptr<LlmScorer>> LlmScorer::Create(const ScorerConfig& config, std::unique_ptr<Backend> backend,
                                                       std::shared_ptr<prometheus::Registry> registry) {
  std::unique_ptr<LlmScorer> s(new LlmScorer());
  s->config_ = config;
  if (s->config_.k < 1 || s->config_.k > 20) return InvalidArgument("k must be in 1..20");
  s->backend_ = std::move(backend);
  auto tmpl = FindPromptTemplate(config.template_id.empty() ? s->backend_->default_template() : config.template_id);
  if (!tmpl.ok()) return tmpl.status().WithContext("--template");
  s->template_ = *tmpl;
  s->template_key_ = s->template_->Key();
  auto l2 = OpenL2Cache(config.l2.empty() ? DefaultL2Spec() : config.l2);
  if (!l2.ok()) return l2.status();
  s->metrics_ = std::make_shared<LlmMetrics>(std::move(registry), std::string(s->backend_->kind()));
  s->cache_ = std::make_unique<TopKCache>(config.l1_entries, std::chrono::seconds(config.l1_ttl_seconds),
                                          std::move(*l2), s->metrics_);
  s->key_memo_ = std::make_unique<PromptKeyMemo>(
      config.key_memo_scenes < 0 ? (config.l1_entries + 7) / 8 : static_cast<size_t>(config.key_memo_scenes));
  s->loaded_at_unix_ms_ = NowUnixMs();
  return s;
}

StatusOr<std::shared_ptr<const TopK>> LlmScorer::Ask(const Prompt& prompt, std::string_view template_key,
                                                     int choices, const core::Scene* scene, core::Action action,
                                                     AnswerTier* tier, const std::string* cache_text,
                                                     const CacheKey* known_key) {
  BackendQuery q{&prompt, template_ == nullptr ? PromptForm::kQuestion : template_->form, choices, scene, action};
  if (template_key != template_key_) q.form = PromptForm::kCompletion;  // label prompts end in "{}"
  auto call = [&]() -> StatusOr<TopK> {
    const auto start = std::chrono::steady_clock::now();
    StatusOr<TopK> r = backend_->Query(q);
    metrics_->BackendRequest(r.status().code(),
                             std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    return r;
  };
  if (!backend_->cacheable()) {
    auto r = call();
    if (!r.ok()) return r.status();
    *tier = AnswerTier::kBackend;
    return std::make_shared<const TopK>(std::move(*r));
  }
  const std::string own_text = cache_text ? std::string() : prompt.CacheText();
  CacheSubject subject{backend_->model_id(), template_key, cache_text ? *cache_text : own_text,
                       choices == kScoreLetters ? config_.k : choices};
  const CacheKey key = known_key ? *known_key : subject.Key();
  auto got = cache_->GetOrCompute(subject, key, call);
  if (!got.ok()) return got.status();
  *tier = got->tier;
  return got->topk;
}

Status LlmScorer::Answer(Item& item, bool top_k) {
  // Replay (the one backend that is not cached) answers by scene id and
  // action: it needs no prompt text.
  if (!item.has_prompt && backend_->cacheable()) {
    item.prompt = template_->Build(*item.scene, item.action);
    item.cache_text = item.prompt.CacheText();
    item.has_prompt = true;
  }
  AnswerTier tier = AnswerTier::kUnspecified;
  auto topk = Ask(item.prompt, template_key_, kScoreLetters, item.scene, item.action, &tier,
                  backend_->cacheable() ? &item.cache_text : nullptr, backend_->cacheable() ? &item.key : nullptr);
  if (!topk.ok()) return topk.status().WithContext(Where(item));
  return Fill(item, **topk, tier, top_k);
}

std::string LlmScorer::Where(const Item& item) {
  return "scenes[" + std::to_string(item.scene_index) + "] ('" + item.scene->id + "') action " +
         std::string(core::ActionKey(item.action));
}

Status LlmScorer::Fill(Item& item, const TopK& topk, AnswerTier tier, bool top_k) {
  auto letters = ReadLetters(topk, kScoreLetters);
  if (!letters.ok()) return letters.status().WithContext(Where(item));
  ActionScore& out = *item.out;
  out.action = item.action;
  out.tier = tier;
  out.expected_score = letters->Expected();
  out.letters.clear();
  out.probability.clear();
  if (!top_k) return Status::Ok();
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

Status LlmScorer::RunParallel(size_t n, const std::function<Status(size_t)>& fn) {
  // The simulated LLM is a local computation: threads would only cost.
  const size_t limit = backend_->kind() == "sim" ? 1 : static_cast<size_t>(std::max(1, config_.backend.http.max_concurrency));
  const size_t workers = std::min<size_t>(n, limit);
  if (workers <= 1) {
    for (size_t i = 0; i < n; ++i) GRACE_RETURN_IF_ERROR(fn(i));
    return Status::Ok();
  }
  std::atomic<size_t> next{0};
  std::atomic<bool> failed{false};
  std::mutex mu;
  Status first;
  size_t first_index = n;
  auto work = [&] {
    for (size_t i = next++; i < n && !failed.load(); i = next++) {
      Status s = fn(i);
      if (!s.ok()) {
        std::lock_guard lock(mu);
        // Report the lowest failing index, so errors do not depend on timing.
        if (i < first_index) {
          first = s;
          first_index = i;
        }
        failed = true;
      }
    }
  };
  std::vector<std::thread> threads;
  for (size_t w = 1; w < workers; ++w) threads.emplace_back(work);
  work();
  for (auto& t : threads) t.join();
  return first;
}

StatusOr<std::vector<SceneScores>> LlmScorer::Score(std::span<const core::Scene> scenes,
                                                    std::span<const core::Action> actions, ScoreOptions options) {
  std::vector<SceneScores> results(scenes.size());
  std::vector<Item> misses;  // what the L1 could not answer
  int64_t l1_hits = 0;
  const bool cacheable = backend_->cacheable();
  for (size_t i = 0; i < scenes.size(); ++i) {
    const core::Scene& scene = scenes[i];
    results[i].scene_id = scene.id;
    std::vector<core::Action> scene_actions;
    if (actions.empty()) {
      scene_actions = core::SceneActions(core::KindOf(scene), scene.using_circle());
    } else {
      scene_actions.assign(actions.begin(), actions.end());
    }
    results[i].scores.resize(scene_actions.size());
    // Cache hits are answered here; only misses are spread over threads.
    ScenePromptKeys keys = cacheable ? key_memo_->Find(scene) : ScenePromptKeys{};
    bool learned = false;
    for (size_t a = 0; a < scene_actions.size(); ++a) {
      Item item{i, &scene, scene_actions[a], &results[i].scores[a], {}, {}, {}, false};
      if (cacheable) {
        if (keys.Has(item.action)) {
          item.key = keys.Get(item.action);
        } else {
          item.prompt = template_->Build(scene, item.action);
          item.cache_text = item.prompt.CacheText();
          item.has_prompt = true;
          item.key = MakeCacheKey(backend_->model_id(), template_key_, item.cache_text, config_.k);
          keys.Set(item.action, item.key);
          learned = true;
        }
        if (auto hit = cache_->PeekL1Uncounted(item.key)) {
          ++l1_hits;
          Status filled = Fill(item, *hit, AnswerTier::kL1, options.top_k);
          if (!filled.ok()) {
            cache_->CountL1Hits(l1_hits);
            return filled;
          }
          continue;
        }
      }
      misses.push_back(std::move(item));
    }
    if (learned) key_memo_->Remember(scene, keys);
  }
  cache_->CountL1Hits(l1_hits);
  if (!cacheable) {
    // Replay answers are table lookups: no threads needed.
    for (Item& item : misses) GRACE_RETURN_IF_ERROR(Answer(item, options.top_k));
    return results;
  }
  GRACE_RETURN_IF_ERROR(RunParallel(misses.size(), [&](size_t m) { return Answer(misses[m], options.top_k); }));
  return results;
}

StatusOr<LabelResult> LlmScorer::LabelExplanation(std::string_view text) {
  if (text.find_first_not_of(" \t\r\n") == std::string_view::npos) {
    return InvalidArgument("text is empty; give the explanation to label");
  }
  if (text.size() > kMaxExplanationChars) {
    return InvalidArgument("text has " + std::to_string(text.size()) + " characters, at most " +
                           std::to_string(kMaxExplanationChars) + " are labelled");
  }
  if (backend_->keyword_labeller()) return KeywordLabels(text);
  LabelResult result;
  Status s = RunParallel(core::kCategoryCount, [&](size_t c) -> Status {
    const auto category = static_cast<core::Category>(c);
    const Prompt prompt = LabelPrompt(category, text);
    AnswerTier tier;
    auto topk = Ask(prompt, kLabelTemplateKey, kLabelLetters, nullptr, core::Action::kUnspecified, &tier);
    const std::string where = "labelling " + std::string(core::Categories()[c].key);
    if (!topk.ok()) return topk.status().WithContext(where);
    auto letters = ReadLetters(**topk, kLabelLetters);
    if (!letters.ok()) return letters.status().WithContext(where);
    SetLabel(result, category, {letters->probability[0], letters->probability[1], letters->probability[2]});
    return Status::Ok();
  });
  if (!s.ok()) return s;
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
