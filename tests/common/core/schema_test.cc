#include "common/core/schema.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace grace::core {
namespace {

Scene ValidCircleScene() {
  Scene s;
  s.id = "250";
  // A row of not_normallized.csv (stamp 250).
  const double row[] = {1, 0, 1, 0, 50, 50, 0, 0, 2.233042, 3.44665, 50, 50, 318.7493, 1000, 1000,
                        164.7493, 0, 0, 0, 0, 0, 0, 0, 50, 0, 50, 0, 0, 2};
  std::copy(std::begin(row), std::end(row), s.features.begin());
  return s;
}

TEST(Schema, HasTwentyNineFeaturesInColumnOrder) {
  ASSERT_EQ(SceneFeatures().size(), 29u);
  EXPECT_EQ(SceneFeatures()[0].column, "Using circle");
  EXPECT_EQ(SceneFeatures()[28].column, "Number of agents in scene");
  EXPECT_EQ(FeatureIndex("Distance to closest human"), 9);
  EXPECT_EQ(FeatureIndex("distance_to_closest_human"), 9);
  EXPECT_FALSE(FeatureIndex("height").has_value());
}

TEST(Schema, EighthSlotDependsOnSceneType) {
  EXPECT_EQ(ActionSlotCount(DatasetKind::kMannersDb), 8);
  EXPECT_EQ(ActionSlotCount(DatasetKind::kMannersDbPlus), 9);
  EXPECT_EQ(SlotAction(DatasetKind::kMannersDb, 7, true), Action::kCleaning);
  EXPECT_EQ(SlotAction(DatasetKind::kMannersDb, 7, false), Action::kStartingConversation);
  EXPECT_EQ(SlotAction(DatasetKind::kMannersDbPlus, 8, true), Action::kStartingConversation);
  EXPECT_FALSE(ActionSlot(DatasetKind::kMannersDb, Action::kCleaning, false).has_value());
}

TEST(Schema, ModelFeaturesAppendRobotOneHotForPlus) {
  Scene s = ValidCircleScene();
  s.robot = Robot::kNao;
  EXPECT_EQ(ModelFeatures(s, DatasetKind::kMannersDb).size(), 29u);
  auto x = ModelFeatures(s, DatasetKind::kMannersDbPlus);
  ASSERT_EQ(x.size(), 32u);
  EXPECT_EQ(x[29], 0.0);
  EXPECT_EQ(x[30], 1.0);
  EXPECT_EQ(x[31], 0.0);
}

TEST(Schema, AcceptsARealScene) { EXPECT_TRUE(ValidateScene(ValidCircleScene()).ok()); }

TEST(Schema, RejectsNaNNamingTheField) {
  Scene s = ValidCircleScene();
  s.features[9] = std::numeric_limits<double>::quiet_NaN();
  Status st = ValidateScene(s, "scenes[2]");
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("scenes[2].features[9] (distance_to_closest_human)"), std::string::npos)
      << st.message();
  EXPECT_NE(st.message().find("nan"), std::string::npos) << st.message();
}

TEST(Schema, RejectsOutOfRangeDirectionAndFractionalCount) {
  Scene s = ValidCircleScene();
  s.features[12] = 500;
  Status st = ValidateScene(s);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("direction_to_closest_human"), std::string::npos);
  EXPECT_NE(st.message().find("500"), std::string::npos);
  s = ValidCircleScene();
  s.features[2] = 1.5;
  st = ValidateScene(s);
  EXPECT_NE(st.message().find("number_of_people"), std::string::npos) << st.message();
}

TEST(Schema, RejectsCircleAndArrowTogether) {
  Scene s = ValidCircleScene();
  s.features[1] = 1;
  EXPECT_EQ(ValidateScene(s).code(), StatusCode::kInvalidArgument);
}

TEST(Schema, WrongFeatureCount) {
  std::vector<double> f(28, 0.0);
  auto s = SceneFromFeatures("x", Robot::kUnspecified, f, "scene.features");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().message(), "scene.features has 28 values, expected 29");
}

TEST(Schema, RobotsAndActionsParse) {
  EXPECT_EQ(ParseRobot("PR2").value(), Robot::kPr2);
  EXPECT_EQ(ParseRobot("ROBOT_PEPPER").value(), Robot::kPepper);
  auto bad = ParseRobot("roomba");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("roomba"), std::string::npos);
  EXPECT_EQ(ParseAction("carry_drinks").value(), Action::kCarryDrinks);
  EXPECT_EQ(ParseAction("ACTION_CARRY_DRINKS").value(), Action::kCarryDrinks);
  EXPECT_EQ(ParseAction("Carry warm food").value(), Action::kCarryWarmFood);
  EXPECT_FALSE(ParseAction("juggling").ok());
}

TEST(Schema, ParseActionAcceptsTheNamesTheFilesAndToolsWrite) {
  EXPECT_EQ(ParseAction("Carry drinks").value(), Action::kCarryDrinks);
  EXPECT_EQ(ParseAction("carry drinks").value(), Action::kCarryDrinks);
  EXPECT_EQ(ParseAction("carry-drinks").value(), Action::kCarryDrinks);
  EXPECT_EQ(ParseAction("carry small objects (plates, toys)").value(), Action::kCarrySmallObjects);
  EXPECT_EQ(ParseAction("Starting_Conversation").value(), Action::kStartingConversation);
  // MANNERS-DB's shared 8th column: resolved by the scene, refused without one.
  for (const char* shared : {"Cleaning (Picking up stuff) / Starting conversation", "cleaning_or_starting_conversation",
                             "CLEANING_OR_STARTING_CONVERSATION"}) {
    EXPECT_TRUE(IsSharedSlotName(shared)) << shared;
    EXPECT_EQ(ParseAction(shared, true).value(), Action::kCleaning) << shared;
    EXPECT_EQ(ParseAction(shared, false).value(), Action::kStartingConversation) << shared;
    auto bare = ParseAction(shared);
    ASSERT_FALSE(bare.ok()) << shared;
    EXPECT_EQ(bare.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(bare.status().message().find("circle scenes"), std::string::npos) << bare.status().message();
  }
  EXPECT_FALSE(IsSharedSlotName("cleaning"));
  // The scene only matters for the shared name.
  EXPECT_EQ(ParseAction("cleaning", false).value(), Action::kCleaning);
  auto unknown = ParseAction("juggling", true);
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("'juggling'"), std::string::npos);
  EXPECT_NE(unknown.status().message().find("carry_drinks"), std::string::npos);
}

TEST(Schema, ScoresMustBeOneToFive) {
  EXPECT_TRUE(ValidateScore(1, "s").ok());
  EXPECT_TRUE(ValidateScore(5, "s").ok());
  Status st = ValidateScore(0, "human_scores[3].score");
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("human_scores[3].score is 0"), std::string::npos) << st.message();
  EXPECT_FALSE(ValidateScore(7, "s").ok());
  EXPECT_FALSE(ValidateScore(std::nan(""), "s").ok());
}

}  // namespace
}  // namespace grace::core
