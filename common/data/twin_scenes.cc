// The twin's scenes: the procedural generator that follows how MANNERS-DB
// scenes were made, and the resampling of real scenes (twin.h).
#include <algorithm>
#include <cmath>
#include <vector>

#include "common/data/sim_llm/random.h"
#include "common/data/sim_llm/scene_features.h"
#include "common/data/twin.h"
#include "common/data/twin_parts.h"

namespace grace::data {
namespace {

double Angle(double degrees) {
  double d = std::fmod(degrees, 360.0);
  return d < 0 ? d + 360.0 : d;
}
bool RobotFaces(double direction) {  // within 45 degrees of the robot's heading (0)
  return direction <= 45.0 || direction >= 315.0;
}

}  // namespace

namespace twin_model {

core::Scene ResampleRealScene(const core::Scene& real, Rng& rng, std::string id, core::Robot robot) {
  core::Scene s = real;
  s.id = std::move(id);
  s.robot = robot;
  const double factor = std::exp(0.08 * Normal(rng));
  for (int f : {kGroupRadius, kDistanceToGroup, kDistanceToClosestHuman, kDistanceTo2ndClosestHuman,
                kDistanceTo3rdClosestHuman, kDistanceToClosestChild, kDistanceToClosestAnimal}) {
    if (Present(s.features[f])) s.features[f] = Clamp(s.features[f] * factor, 0.0, 49.0);
  }
  if (s.features[kUsingCircle] >= 0.5) {
    s.features[kRobotWorkRadius] = Clamp(s.features[kRobotWorkRadius] * std::exp(0.08 * Normal(rng)), 0.5, 3.0);
  }
  return s;
}

}  // namespace twin_model


core::Scene GenerateScene(uint64_t seed, std::string id, core::Robot robot) {
  Rng rng(seed);
  core::Scene s;
  s.id = std::move(id);
  s.robot = robot;
  auto& x = s.features;
  const bool circle = Bernoulli(rng, 0.524);  // MANNERS-DB: 393 of 750
  x[kUsingCircle] = circle ? 1 : 0;
  x[kUsingArrow] = circle ? 0 : 1;
  x[kRobotWorkRadius] = circle ? UniformIn(rng, 0.5, 3.0) : 0.0;
  const int people = static_cast<int>(UniformBelow(rng, 7));  // 0..6 standing people
  const int group = Bernoulli(rng, 0.27) ? 3 + static_cast<int>(UniformBelow(rng, 3)) : 0;
  const int children = Bernoulli(rng, 0.2) ? 1 + static_cast<int>(UniformBelow(rng, 2)) : 0;
  const int animals = Bernoulli(rng, 0.22) ? 1 : 0;
  x[kNumberOfPeople] = people;
  x[kNumberOfPeopleInGroup] = group;
  x[kNumberOfChildren] = children;
  x[kNumberOfAnimals] = animals;
  x[kNumberOfPeopleOnSofa] = Bernoulli(rng, 0.2) ? 1 + static_cast<int>(UniformBelow(rng, 2)) : 0;
  x[kMusicPlaying] = Bernoulli(rng, 0.09) ? 1 : 0;
  x[kNumberOfAgentsInScene] = people + children + animals + 1;
  // Positions of people and children around the robot: distance, direction.
  struct Human {
    double d, dir;
    bool faces_robot;
  };
  std::vector<Human> humans;
  for (int i = 0; i < people + children; ++i) {
    humans.push_back({UniformIn(rng, 0.4, 7.0), UniformIn(rng, 0.0, 360.0), Bernoulli(rng, 0.3)});
  }
  std::sort(humans.begin(), humans.end(), [](const Human& a, const Human& b) { return a.d < b.d; });
  const int distance_to[3] = {kDistanceToClosestHuman, kDistanceTo2ndClosestHuman, kDistanceTo3rdClosestHuman};
  const int direction_to[3] = {kDirectionToClosestHuman, kDirectionTo2ndClosestHuman, kDirectionTo3rdClosestHuman};
  const int robot_facing[3] = {kRobotFacingClosestHuman, kRobotFacing2ndClosestHuman, kRobotFacing3rdClosestHuman};
  const int facing_robot[3] = {kClosestHumanFacingRobot, k2ndClosestHumanFacingRobot, k3rdClosestHumanFacingRobot};
  for (int i = 0; i < 3; ++i) {
    if (i < static_cast<int>(humans.size())) {
      x[distance_to[i]] = humans[i].d;
      x[direction_to[i]] = humans[i].dir;
      x[robot_facing[i]] = RobotFaces(humans[i].dir) ? 1 : 0;
      x[facing_robot[i]] = humans[i].faces_robot ? 1 : 0;
    } else {
      x[distance_to[i]] = core::kAbsentDistance;
      x[direction_to[i]] = core::kAbsentDirection;
    }
  }
  x[kDirectionFromClosestHumanToRobot] =
      humans.empty() ? core::kAbsentDirection
                     : Angle(humans[0].faces_robot ? UniformIn(rng, -30, 30) : UniformIn(rng, 40, 320));
  if (group > 0) {
    x[kGroupRadius] = UniformIn(rng, 0.5, 1.5);
    x[kDistanceToGroup] = UniformIn(rng, 0.0, 6.0);
    x[kRobotWithinGroup] = x[kDistanceToGroup] < 0.5 ? 1 : 0;
    x[kRobotFacingGroup] = Bernoulli(rng, 0.4) ? 1 : 0;
  } else {
    x[kGroupRadius] = core::kAbsentDistance;
    x[kDistanceToGroup] = core::kAbsentDistance;
    x[kRobotWithinGroup] = 0;
    x[kRobotFacingGroup] = 0;
  }
  if (children > 0) {
    // The closest child is one of the humans placed above (children were
    // appended after the adults before sorting, so draw its distance anew
    // no closer than the closest human).
    x[kDistanceToClosestChild] = x[kDistanceToClosestHuman] + UniformIn(rng, 0.0, 2.0);
  } else {
    x[kDistanceToClosestChild] = core::kAbsentDistance;
  }
  x[kDistanceToClosestAnimal] = animals > 0 ? UniformIn(rng, 0.4, 6.0) : core::kAbsentDistance;
  return s;
}

}  // namespace grace::data
