#include "common/llm/prompt_key_memo.h"

#include <algorithm>
#include <cstring>
#include <string_view>

namespace grace::llm {

PromptKeyMemo::PromptKeyMemo(size_t capacity, int shards) : capacity_(capacity) {
  const int n = std::max(1, shards);
  for (int i = 0; i < n; ++i) {
    auto shard = std::make_unique<Shard>();
    shard->capacity = (capacity + n - 1) / n;
    shards_.push_back(std::move(shard));
  }
}

bool PromptKeyMemo::SceneInputs::operator==(const SceneInputs& other) const {
  // Bitwise, like the prompt: -0.0 and 0.0 print differently.
  return hash == other.hash && robot == other.robot && std::memcmp(features.data(), other.features.data(), sizeof features) == 0;
}

PromptKeyMemo::SceneInputs PromptKeyMemo::InputsOf(const core::Scene& scene) {
  SceneInputs inputs{scene.robot, scene.features, 0};
  const std::string_view bytes(reinterpret_cast<const char*>(inputs.features.data()), sizeof inputs.features);
  inputs.hash = static_cast<size_t>(Hash64(bytes, 0x452821E638D01377ull + static_cast<uint64_t>(scene.robot)));
  return inputs;
}

ScenePromptKeys PromptKeyMemo::Find(const core::Scene& scene) {
  if (capacity_ == 0) return {};
  const SceneInputs inputs = InputsOf(scene);
  Shard& shard = ShardOf(inputs);
  std::lock_guard lock(shard.mu);
  auto it = shard.scenes.find(inputs);
  return it == shard.scenes.end() ? ScenePromptKeys{} : it->second;
}

void PromptKeyMemo::Remember(const core::Scene& scene, const ScenePromptKeys& keys) {
  if (capacity_ == 0 || keys.known.none()) return;
  const SceneInputs inputs = InputsOf(scene);
  Shard& shard = ShardOf(inputs);
  std::lock_guard lock(shard.mu);
  auto [it, inserted] = shard.scenes.try_emplace(inputs);
  for (size_t a = 0; a < keys.by_action.size(); ++a) {
    if (!keys.known[a]) continue;
    it->second.by_action[a] = keys.by_action[a];
    it->second.known.set(a);
  }
  if (!inserted) return;
  shard.order.push_back(inputs);
  while (shard.order.size() > shard.capacity) {
    shard.scenes.erase(shard.order.front());
    shard.order.pop_front();
  }
}

size_t PromptKeyMemo::size() const {
  size_t n = 0;
  for (const auto& shard : shards_) {
    std::lock_guard lock(shard->mu);
    n += shard->scenes.size();
  }
  return n;
}

}  // namespace grace::llm
