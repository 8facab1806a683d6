#include "common/llm/prompt_key_memo.h"

#include <string>

#include <gtest/gtest.h>

#include "common/data/twin.h"

namespace grace::llm {
namespace {

core::Scene SceneOf(uint64_t seed, core::Robot robot = core::Robot::kPepper) {
  return data::GenerateScene(seed, "s" + std::to_string(seed), robot);
}

ScenePromptKeys KeysFor(int tag, std::initializer_list<core::Action> actions) {
  ScenePromptKeys keys;
  for (core::Action a : actions) keys.Set(a, MakeCacheKey("m", "t@1", std::to_string(tag) + std::string(core::ActionKey(a)), 5));
  return keys;
}

TEST(PromptKeyMemoTest, RemembersKeysBySceneContentNotId) {
  PromptKeyMemo memo(100);
  const core::Scene a = SceneOf(1);
  memo.Remember(a, KeysFor(1, {core::Action::kVacuumCleaning, core::Action::kMoppingTheFloor}));
  core::Scene same = a;
  same.id = "another id";
  const ScenePromptKeys found = memo.Find(same);
  EXPECT_TRUE(found.Has(core::Action::kVacuumCleaning));
  EXPECT_TRUE(found.Has(core::Action::kMoppingTheFloor));
  EXPECT_FALSE(found.Has(core::Action::kCarryWarmFood));
  EXPECT_EQ(found.Get(core::Action::kMoppingTheFloor), KeysFor(1, {core::Action::kMoppingTheFloor}).Get(core::Action::kMoppingTheFloor));
}

TEST(PromptKeyMemoTest, AnyFeatureOrTheRobotMakesADifferentScene) {
  PromptKeyMemo memo(100);
  const core::Scene a = SceneOf(2);
  memo.Remember(a, KeysFor(2, {core::Action::kMoppingTheFloor}));
  for (size_t f = 0; f < a.features.size(); ++f) {
    core::Scene changed = a;
    changed.features[f] += 0.25;
    EXPECT_FALSE(memo.Find(changed).Has(core::Action::kMoppingTheFloor)) << "feature " << f;
  }
  // -0.0 prints differently from 0.0, so it is another prompt.
  core::Scene negative_zero = a;
  bool any_zero = false;
  for (double& v : negative_zero.features) {
    if (v == 0.0) {
      v = -0.0;
      any_zero = true;
    }
  }
  ASSERT_TRUE(any_zero) << "the generated scene should have a zero feature";
  EXPECT_FALSE(memo.Find(negative_zero).Has(core::Action::kMoppingTheFloor));
  core::Scene other_robot = a;
  other_robot.robot = core::Robot::kNao;
  EXPECT_FALSE(memo.Find(other_robot).Has(core::Action::kMoppingTheFloor));
}

TEST(PromptKeyMemoTest, MergesKeysLearnedLater) {
  PromptKeyMemo memo(100);
  const core::Scene a = SceneOf(3);
  memo.Remember(a, KeysFor(3, {core::Action::kMoppingTheFloor}));
  memo.Remember(a, KeysFor(3, {core::Action::kCleaning}));
  const ScenePromptKeys found = memo.Find(a);
  EXPECT_TRUE(found.Has(core::Action::kMoppingTheFloor));
  EXPECT_TRUE(found.Has(core::Action::kCleaning));
  EXPECT_EQ(memo.size(), 1u);
}

TEST(PromptKeyMemoTest, ForgetsTheOldestSceneBeyondCapacity) {
  PromptKeyMemo memo(4, /*shards=*/1);
  for (uint64_t s = 10; s < 16; ++s) memo.Remember(SceneOf(s), KeysFor(int(s), {core::Action::kMoppingTheFloor}));
  EXPECT_EQ(memo.size(), 4u);
  EXPECT_FALSE(memo.Find(SceneOf(10)).Has(core::Action::kMoppingTheFloor));
  EXPECT_FALSE(memo.Find(SceneOf(11)).Has(core::Action::kMoppingTheFloor));
  EXPECT_TRUE(memo.Find(SceneOf(15)).Has(core::Action::kMoppingTheFloor));
}

TEST(PromptKeyMemoTest, CapacityZeroRemembersNothing) {
  PromptKeyMemo memo(0);
  memo.Remember(SceneOf(4), KeysFor(4, {core::Action::kMoppingTheFloor}));
  EXPECT_EQ(memo.size(), 0u);
  EXPECT_TRUE(memo.Find(SceneOf(4)).known.none());
}

}  // namespace
}  // namespace grace::llm
