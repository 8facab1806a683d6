// The simulated LLM and the consensus model it answers from (scenes from
// the twin's generator).
#include "common/data/sim_llm/sim_llm.h"

#include <utility>

#include <gtest/gtest.h>

#include "common/data/sim_llm/consensus.h"
#include "common/data/sim_llm/scene_features.h"
#include "common/data/twin.h"

namespace grace::data {
namespace {

// The named indices the models read features by are the schema's order.
TEST(SceneFeatureIndex, NamesFollowTheSchemaKeys) {
  const std::pair<SceneFeatureIndex, const char*> kNames[] = {
      {kUsingCircle, "using_circle"},
      {kUsingArrow, "using_arrow"},
      {kNumberOfPeople, "number_of_people"},
      {kNumberOfPeopleInGroup, "number_of_people_in_group"},
      {kGroupRadius, "group_radius"},
      {kDistanceToGroup, "distance_to_group"},
      {kRobotWithinGroup, "robot_within_group"},
      {kRobotFacingGroup, "robot_facing_group"},
      {kRobotWorkRadius, "robot_work_radius"},
      {kDistanceToClosestHuman, "distance_to_closest_human"},
      {kDistanceTo2ndClosestHuman, "distance_to_2nd_closest_human"},
      {kDistanceTo3rdClosestHuman, "distance_to_3rd_closest_human"},
      {kDirectionToClosestHuman, "direction_to_closest_human"},
      {kDirectionTo2ndClosestHuman, "direction_to_2nd_closest_human"},
      {kDirectionTo3rdClosestHuman, "direction_to_3rd_closest_human"},
      {kDirectionFromClosestHumanToRobot, "direction_from_closest_human_to_robot"},
      {kRobotFacingClosestHuman, "robot_facing_closest_human"},
      {kRobotFacing2ndClosestHuman, "robot_facing_2nd_closest_human"},
      {kRobotFacing3rdClosestHuman, "robot_facing_3rd_closest_human"},
      {kClosestHumanFacingRobot, "closest_human_facing_robot"},
      {k2ndClosestHumanFacingRobot, "2nd_closest_human_facing_robot"},
      {k3rdClosestHumanFacingRobot, "3rd_closest_human_facing_robot"},
      {kNumberOfChildren, "number_of_children"},
      {kDistanceToClosestChild, "distance_to_closest_child"},
      {kNumberOfAnimals, "number_of_animals"},
      {kDistanceToClosestAnimal, "distance_to_closest_animal"},
      {kNumberOfPeopleOnSofa, "number_of_people_on_sofa"},
      {kMusicPlaying, "music_playing"},
      {kNumberOfAgentsInScene, "number_of_agents_in_scene"},
  };
  ASSERT_EQ(std::size(kNames), static_cast<size_t>(core::kSceneFeatureCount));
  for (const auto& [index, key] : kNames) EXPECT_EQ(core::FeatureIndex(key), static_cast<int>(index)) << key;
}

TEST(Twin, ConsensusFollowsTheHandWrittenModel) {
  // An empty room vs the same room with a child right beside the robot.
  core::Scene empty = GenerateScene(1, "e", core::Robot::kPepper);
  for (double& v : empty.features) v = 0;
  empty.features[0] = 1;  // circle
  empty.features[8] = 2.0;
  for (int f : {4, 5, 9, 10, 11, 23, 25}) empty.features[f] = core::kAbsentDistance;
  for (int f : {12, 13, 14, 15}) empty.features[f] = core::kAbsentDirection;
  empty.features[28] = 1;
  ASSERT_TRUE(core::ValidateScene(empty).ok()) << core::ValidateScene(empty).message();
  core::Scene child = empty;
  child.features[22] = 1;
  child.features[23] = 0.5;
  child.features[9] = 0.5;
  child.features[12] = 10;
  child.features[15] = 190;
  child.features[28] = 2;
  ASSERT_TRUE(core::ValidateScene(child).ok());
  for (core::Action a : {core::Action::kVacuumCleaning, core::Action::kCarryWarmFood}) {
    EXPECT_GT(ConsensusScore(empty, a), ConsensusScore(child, a) + 0.3) << core::ActionKey(a);
  }
  const auto c = SceneReadings(child);
  EXPECT_LT(c[1], 0);  // safety: dangerous
  EXPECT_LT(c[5], 0);  // proximity: close
  // A bigger robot is more capable of carrying big objects.
  core::Scene nao = empty, pr2 = empty;
  nao.robot = core::Robot::kNao;
  pr2.robot = core::Robot::kPr2;
  EXPECT_GT(ConsensusScore(pr2, core::Action::kCarryBigObjects), ConsensusScore(nao, core::Action::kCarryBigObjects));
}

TEST(SimLlm, PresetsAndDeterminism) {
  ASSERT_EQ(SimLlmPresets().size(), 5u);
  for (const char* name : {"flan-t5-xxl", "llama-3.1-8b", "llama-3.1-70b", "gpt-4o-mini", "gpt-4o"}) {
    ASSERT_NE(FindSimLlmPreset(name), nullptr) << name;
  }
  EXPECT_EQ(FindSimLlmPreset("gpt-5"), nullptr);
  const core::Scene s = GenerateScene(11, "s", core::Robot::kPr2);
  const auto& p = *FindSimLlmPreset("gpt-4o");
  const auto a = SimulatedAnswerProbabilities(p, s, core::Action::kCarryDrinks);
  EXPECT_EQ(a, SimulatedAnswerProbabilities(p, s, core::Action::kCarryDrinks));
  double sum = 0;
  for (double x : a) {
    EXPECT_GT(x, 0);
    sum += x;
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  // The scene id does not matter, the features do.
  core::Scene renamed = s;
  renamed.id = "other";
  EXPECT_EQ(a, SimulatedAnswerProbabilities(p, renamed, core::Action::kCarryDrinks));
  EXPECT_NE(a, SimulatedAnswerProbabilities(p, s, core::Action::kCarryWarmFood));
  EXPECT_NE(a, SimulatedAnswerProbabilities(*FindSimLlmPreset("flan-t5-xxl"), s, core::Action::kCarryDrinks));
}

}  // namespace
}  // namespace grace::data
