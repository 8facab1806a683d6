// Property tests of the top-k cache key: many seeded random requests
// (scene, action, template, model, k) hashed here and in two separate helper
// processes (cache_key_main.cc) give the same keys, so an L2 entry written by
// one grace-llm is found by another; changing one field of a request changes
// its key, except a feature change the prompt text does not show (the key
// covers the prompt, not the scene); and Hex / FromHex round trip.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <unistd.h>

#include "tests/common/core/random_scene.h"
#include "tests/common/llm/cache_key_request.h"

namespace grace::llm {
namespace {

using core::proptest::PropertySeed;
using core::proptest::RandomScene;
using keytest::KeyRequest;

constexpr int kCases = 1000;

KeyRequest RandomRequest(std::mt19937_64& rng) {
  KeyRequest r;
  static const char* kModels[] = {"flan-t5-xl", "gpt-3.5-turbo", "text-davinci-003", "sim"};
  r.model_id = kModels[rng() % 4];
  const auto templates = PromptTemplates();
  r.template_key = templates[rng() % templates.size()].Key();
  r.k = 1 + static_cast<int>(rng() % 20);
  r.scene = RandomScene(rng);
  const auto actions = core::SceneActions(core::KindOf(r.scene), r.scene.using_circle());
  r.action = actions[rng() % actions.size()];
  return r;
}

// The keys the helper process prints for `lines`, one per line.
std::vector<std::string> KeysInAnotherProcess(const std::vector<std::string>& lines, const std::string& dir) {
  const std::string helper = std::string(GRACE_BINARY_DIR) + "/tests/common/llm/llm_cache_key_main";
  EXPECT_TRUE(std::filesystem::exists(helper)) << helper;
  const std::string in = dir + "/requests.tsv";
  {
    std::ofstream out(in, std::ios::trunc);
    for (const auto& l : lines) out << l << "\n";
  }
  std::vector<std::string> keys;
  FILE* p = popen(("'" + helper + "' < '" + in + "'").c_str(), "r");
  EXPECT_NE(p, nullptr);
  if (!p) return keys;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) {
    std::string key(buf);
    if (!key.empty() && key.back() == '\n') key.pop_back();
    keys.push_back(key);
  }
  EXPECT_EQ(pclose(p), 0);
  return keys;
}

class CacheKeyProperty : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (std::filesystem::temp_directory_path() / ("grace-cache-key-" + std::to_string(getpid()))).string();
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string dir_;
};

TEST_F(CacheKeyProperty, SameRequestsGiveTheSameKeysInTwoSeparateProcesses) {
  std::mt19937_64 rng(PropertySeed());
  std::vector<KeyRequest> requests;
  std::vector<std::string> lines, here;
  for (int c = 0; c < kCases; ++c) {
    requests.push_back(RandomRequest(rng));
    requests.back().scene.id = "scene-" + std::to_string(c);
    lines.push_back(keytest::ToLine(requests.back()));
    auto key = keytest::KeyOf(requests.back());
    ASSERT_TRUE(key.ok()) << key.status().ToString();
    here.push_back(key->Hex());
  }
  const auto first = KeysInAnotherProcess(lines, dir_);
  const auto second = KeysInAnotherProcess(lines, dir_);
  ASSERT_EQ(first.size(), lines.size());
  ASSERT_EQ(second.size(), lines.size());
  std::set<std::string> distinct;
  for (size_t c = 0; c < lines.size(); ++c) {
    EXPECT_EQ(first[c], here[c]) << "case " << c << ": " << lines[c];
    EXPECT_EQ(second[c], here[c]) << "case " << c << ": " << lines[c];
    distinct.insert(here[c]);
  }
  // Random requests practically never share a prompt: distinct keys.
  EXPECT_EQ(distinct.size(), lines.size());
}

TEST_F(CacheKeyProperty, ChangingOneFieldChangesTheKeyUnlessThePromptIsTheSame) {
  std::mt19937_64 rng(PropertySeed() + 1);
  const auto templates = PromptTemplates();
  int feature_changes = 0, visible_feature_changes = 0;
  for (int c = 0; c < kCases; ++c) {
    SCOPED_TRACE("seed " + std::to_string(PropertySeed() + 1) + " case " + std::to_string(c));
    const KeyRequest base = RandomRequest(rng);
    const auto base_key = keytest::KeyOf(base);
    ASSERT_TRUE(base_key.ok());
    KeyRequest changed = base;
    std::string what;
    bool must_differ = true;
    switch (rng() % 5) {
      case 0:
        changed.model_id += "-v2";
        what = "model";
        break;
      case 1: {  // one of the other templates
        size_t at = 0;
        while (templates[at].Key() != base.template_key) ++at;
        changed.template_key = templates[(at + 1 + rng() % (templates.size() - 1)) % templates.size()].Key();
        what = "template";
        break;
      }
      case 2:
        changed.k = base.k + 1 + static_cast<int>(rng() % 5);
        what = "k";
        break;
      case 3: {
        const auto actions = core::SceneActions(core::KindOf(base.scene), base.scene.using_circle());
        changed.action = actions[(std::find(actions.begin(), actions.end(), base.action) - actions.begin() + 1 +
                                  rng() % (actions.size() - 1)) %
                                 actions.size()];
        what = "action";
        break;
      }
      default: {
        // Another random value of one feature: the key must change exactly
        // when the prompt text does (some features, or a change in the
        // third decimal, are not in the text).
        const KeyRequest other = RandomRequest(rng);
        const int i = 2 + static_cast<int>(rng() % (core::kSceneFeatureCount - 2));
        changed.scene.features[i] = other.scene.features[i];
        what = "feature " + std::to_string(i);
        must_differ = *keytest::CacheText(changed) != *keytest::CacheText(base);
        ++feature_changes;
        visible_feature_changes += must_differ;
      }
    }
    const auto changed_key = keytest::KeyOf(changed);
    ASSERT_TRUE(changed_key.ok());
    if (must_differ) {
      EXPECT_NE(changed_key->Hex(), base_key->Hex()) << what << " changed, key did not: " << keytest::ToLine(base);
    } else {
      EXPECT_EQ(changed_key->Hex(), base_key->Hex()) << what << ": same prompt, different key";
    }
  }
  // The feature cases must mostly be visible, or they test nothing.
  EXPECT_GT(visible_feature_changes, feature_changes / 4) << visible_feature_changes << " of " << feature_changes;
}

TEST(CacheKeyHex, RoundTripsAndRefusesWhatIsNotAKey) {
  std::mt19937_64 rng(PropertySeed() + 2);
  for (int c = 0; c < 10000; ++c) {
    const CacheKey key{rng(), rng()};
    CacheKey back;
    ASSERT_TRUE(CacheKey::FromHex(key.Hex(), &back)) << key.Hex();
    EXPECT_EQ(back, key);
    std::string bad = key.Hex();
    bad[rng() % bad.size()] = "gXZ-G "[rng() % 6];
    EXPECT_FALSE(CacheKey::FromHex(bad, &back)) << bad;
    EXPECT_FALSE(CacheKey::FromHex(key.Hex().substr(0, rng() % 32), &back));
  }
}

}  // namespace
}  // namespace grace::llm
