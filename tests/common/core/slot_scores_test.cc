#include "common/core/slot_scores.h"

#include <gtest/gtest.h>

namespace grace::core {
namespace {

TEST(SlotScores, MannersDbEighthSlotFollowsTheSceneType) {
  const SlotScores circle(DatasetKind::kMannersDb, true);
  const SlotScores arrow(DatasetKind::kMannersDb, false);
  EXPECT_EQ(circle.size(), 8);
  EXPECT_EQ(circle.action(7), Action::kCleaning);
  EXPECT_EQ(arrow.action(7), Action::kStartingConversation);
  EXPECT_EQ(circle.slot(Action::kCleaning), 7);
  EXPECT_FALSE(circle.slot(Action::kStartingConversation).has_value());
  EXPECT_EQ(arrow.slot(Action::kStartingConversation), 7);
  EXPECT_FALSE(arrow.slot(Action::kCleaning).has_value());
  EXPECT_EQ(circle.slot(Action::kCarryDrinks), 4);
  EXPECT_EQ(circle.actions(), SceneActions(DatasetKind::kMannersDb, true));
}

TEST(SlotScores, MannersDbPlusHasNineSlotsInEitherSceneType) {
  for (bool circle : {true, false}) {
    const SlotScores s(DatasetKind::kMannersDbPlus, circle);
    EXPECT_EQ(s.size(), 9);
    EXPECT_EQ(s.action(7), Action::kCleaning);
    EXPECT_EQ(s.action(8), Action::kStartingConversation);
  }
}

TEST(SlotScores, ForTakesKindAndTypeFromTheScene) {
  Scene scene;
  scene.robot = Robot::kNao;
  scene.features[kUsingArrowIndex] = 1;
  const SlotScores s = SlotScores::For(scene);
  EXPECT_EQ(s.kind(), DatasetKind::kMannersDbPlus);
  EXPECT_FALSE(s.using_circle());
  scene.robot = Robot::kUnspecified;
  EXPECT_EQ(SlotScores::For(scene).kind(), DatasetKind::kMannersDb);
}

TEST(SlotScores, SetGetAndWhatIsMissing) {
  SlotScores s(DatasetKind::kMannersDb, false);
  EXPECT_EQ(s.FirstMissing(), Action::kVacuumCleaning);
  EXPECT_FALSE(s.Get(Action::kCarryDrinks).has_value());
  EXPECT_TRUE(s.Set(Action::kCarryDrinks, 3.5));
  EXPECT_FALSE(s.Set(Action::kCleaning, 2.0));  // an arrow scene has no cleaning
  EXPECT_FALSE(s.Get(Action::kCleaning).has_value());
  EXPECT_EQ(s.Get(Action::kCarryDrinks), 3.5);
  EXPECT_TRUE(s.has(4));
  EXPECT_DOUBLE_EQ(s[4], 3.5);
  const std::vector<Action> asked = {Action::kCarryDrinks, Action::kMoppingTheFloor};
  EXPECT_EQ(s.FirstMissing(asked), Action::kMoppingTheFloor);
  for (int slot = 0; slot < s.size(); ++slot) s.Set(slot, 1.0 + slot * 0.5);
  EXPECT_FALSE(s.FirstMissing().has_value());
  EXPECT_FALSE(s.FirstMissing(asked).has_value());
  EXPECT_EQ(s.Get(Action::kStartingConversation), 4.5);
}

}  // namespace
}  // namespace grace::core
