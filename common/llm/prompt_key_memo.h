// The cache keys of a scene's prompts, remembered by the scene's content.
//
// A cache key is a hash of the full prompt text, and building that text
// (number formatting, ~1 kB per action) and hashing it is most of the cost
// of a cached Score. The prompt is a pure function of (template, robot,
// features, action), so for a scene seen before the keys can be looked up by
// those inputs instead: one 29-double comparison per scene rather than nine
// prompt builds. The memo only maps inputs to keys; answers still come from
// the cache tiers (with their TTL, eviction and counters), so it never
// serves anything the cache would not.
#pragma once

#include <array>
#include <bitset>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <vector>

#include "common/core/schema.h"
#include "common/llm/cache_key.h"

namespace grace::llm {

// The keys known for one scene, by action number.
struct ScenePromptKeys {
  std::array<CacheKey, core::kActionCount + 1> by_action{};
  std::bitset<core::kActionCount + 1> known;

  bool Has(core::Action a) const { return known[static_cast<size_t>(a)]; }
  const CacheKey& Get(core::Action a) const { return by_action[static_cast<size_t>(a)]; }
  void Set(core::Action a, const CacheKey& key) {
    by_action[static_cast<size_t>(a)] = key;
    known.set(static_cast<size_t>(a));
  }
};

class PromptKeyMemo {
 public:
  // capacity: scenes remembered (0 disables the memo); beyond it the oldest
  // scene of a shard is forgotten first.
  explicit PromptKeyMemo(size_t capacity, int shards = 16);

  // The keys remembered for a scene with the same robot and features (none
  // known when it was not seen, or was forgotten).
  ScenePromptKeys Find(const core::Scene& scene);
  // Adds the known keys of `keys` to what the scene has.
  void Remember(const core::Scene& scene, const ScenePromptKeys& keys);

  size_t size() const;
  size_t capacity() const { return capacity_; }

 private:
  struct SceneInputs {
    core::Robot robot = core::Robot::kUnspecified;
    std::array<double, core::kSceneFeatureCount> features{};
    size_t hash = 0;  // of robot and features, computed once
    bool operator==(const SceneInputs& other) const;
  };
  struct SceneInputsHash {
    size_t operator()(const SceneInputs& s) const { return s.hash; }
  };
  struct Shard {
    mutable std::mutex mu;
    std::unordered_map<SceneInputs, ScenePromptKeys, SceneInputsHash> scenes;
    std::deque<SceneInputs> order;  // insertion order, oldest first
    size_t capacity = 0;
  };
  static SceneInputs InputsOf(const core::Scene& scene);
  Shard& ShardOf(const SceneInputs& inputs) { return *shards_[(inputs.hash >> 7) % shards_.size()]; }

  size_t capacity_;
  std::vector<std::unique_ptr<Shard>> shards_;
};

}  // namespace grace::llm
