// The 29 MANNERS-DB scene features by name, for the models that read a raw
// scene feature by feature (the consensus model here, the twin's scene
// generator, disagreement model and explanation text in common/data).
// Order and meaning: core::SceneFeatures(); the names follow its keys.
#pragma once

#include "common/core/schema.h"

namespace grace::data {

enum SceneFeatureIndex : int {
  kUsingCircle = 0,
  kUsingArrow,
  kNumberOfPeople,
  kNumberOfPeopleInGroup,
  kGroupRadius,
  kDistanceToGroup,
  kRobotWithinGroup,
  kRobotFacingGroup,
  kRobotWorkRadius,
  kDistanceToClosestHuman,
  kDistanceTo2ndClosestHuman,
  kDistanceTo3rdClosestHuman,
  kDirectionToClosestHuman,
  kDirectionTo2ndClosestHuman,
  kDirectionTo3rdClosestHuman,
  kDirectionFromClosestHumanToRobot,
  kRobotFacingClosestHuman,
  kRobotFacing2ndClosestHuman,
  kRobotFacing3rdClosestHuman,
  kClosestHumanFacingRobot,
  k2ndClosestHumanFacingRobot,
  k3rdClosestHumanFacingRobot,
  kNumberOfChildren,
  kDistanceToClosestChild,
  kNumberOfAnimals,
  kDistanceToClosestAnimal,
  kNumberOfPeopleOnSofa,
  kMusicPlaying,
  kNumberOfAgentsInScene,
};
static_assert(kNumberOfAgentsInScene + 1 == core::kSceneFeatureCount);
static_assert(kUsingCircle == core::kUsingCircleIndex && kUsingArrow == core::kUsingArrowIndex);

// A distance feature names someone or something (MANNERS-DB writes
// core::kAbsentDistance when there is nobody).
inline bool Present(double distance) { return distance < core::kAbsentDistance; }

}  // namespace grace::data
