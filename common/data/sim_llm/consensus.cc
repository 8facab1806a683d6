#include "common/data/sim_llm/consensus.h"

#include <algorithm>
#include <cmath>

#include "common/data/sim_llm/scene_features.h"

// Fitted parameters are GRACE_TWIN_PARAM: constexpr in the library; an
// offline fitting program (see `grace data calibrate`) may define it as
// `inline` to make them adjustable while it searches.
#ifndef GRACE_TWIN_PARAM
#define GRACE_TWIN_PARAM inline constexpr
#endif

namespace grace::data {
namespace {

constexpr int kActions = core::kActionCount;
constexpr int kCategories = core::kCategoryCount;
int ActionIndex(core::Action a) { return static_cast<int>(a) - 1; }

// std::min / std::max order: NaN clamps to lo, as the twin always did.
double Clamp(double v, double lo, double hi) { return std::min(hi, std::max(lo, v)); }

// How much each category reading moves each action's appropriateness
// (columns: human_state, safety, robot_direction, working_area,
// robot_capability, robot_proximity, crowd). Hand-written: cleaning with
// the floor machines depends on people nearby, their state and the crowd;
// carrying warm food/drinks on safety around children and animals; big
// objects on the robot's capability and space; conversation on whether
// people are available and the robot faces them.
constexpr double kSensitivity[kActions][kCategories] = {
    {0.45, 0.20, 0.05, 0.30, 0.10, 0.45, 0.45},  // vacuum_cleaning
    {0.40, 0.20, 0.05, 0.30, 0.10, 0.45, 0.45},  // mopping_the_floor
    {0.15, 0.50, 0.10, 0.05, 0.15, 0.10, 0.15},  // carry_warm_food
    {0.15, 0.30, 0.10, 0.05, 0.15, 0.10, 0.15},  // carry_cold_food
    {0.15, 0.35, 0.10, 0.05, 0.15, 0.10, 0.15},  // carry_drinks
    {0.10, 0.25, 0.05, 0.10, 0.15, 0.15, 0.15},  // carry_small_objects
    {0.25, 0.35, 0.05, 0.25, 0.45, 0.30, 0.35},  // carry_big_objects
    {0.30, 0.20, 0.05, 0.25, 0.15, 0.30, 0.35},  // cleaning (picking up stuff)
    {0.60, 0.05, 0.45, 0.00, 0.10, 0.00, 0.15},  // starting_conversation
};

// Per-action offset and gain of the consensus, fitted (grace data calibrate)
// so the twin's per-action mean and std over annotations match real
// MANNERS-DB; cleaning is fitted on circle scenes and starting_conversation
// on arrow scenes, the scenes where MANNERS-DB asked about them.
GRACE_TWIN_PARAM double kOffset[kActions] = {2.204, 2.316, 2.786, 3.103, 3.076, 3.315, 1.949, 3.204, 2.752};
GRACE_TWIN_PARAM double kGain[kActions] = {1.667, 1.678, 1.124, 1.267, 1.220, 1.084, 1.438, 1.581, 1.551};

}  // namespace

core::Labels SceneReadings(const core::Scene& scene) {
  const auto& x = scene.features;
  const double group = x[kNumberOfPeopleInGroup];
  const double humans = x[kNumberOfPeople] + group;
  const double children = x[kNumberOfChildren];
  double d_human = x[kDistanceToClosestHuman];
  if (group > 0 && Present(x[kDistanceToGroup])) d_human = std::min(d_human, x[kDistanceToGroup]);
  const bool anyone = humans > 0 || children > 0;
  core::Labels c{};
  // human_state: people resting on the sofa or listening to music are busy;
  // a person facing the robot is available.
  c[0] = anyone ? Clamp(0.35 - 0.45 * std::min(x[kNumberOfPeopleOnSofa], 2.0) - 0.55 * x[kMusicPlaying] +
                            0.25 * x[kClosestHumanFacingRobot],
                        -1, 1)
                : 0.5;
  // safety: a child or an animal near the robot is the danger.
  const double child_near = children > 0 && Present(x[kDistanceToClosestChild])
                                ? std::exp(-std::max(x[kDistanceToClosestChild] - 0.5, 0.0) / 1.5)
                                : 0.0;
  const double animal_near = x[kNumberOfAnimals] > 0 && Present(x[kDistanceToClosestAnimal])
                                 ? std::exp(-std::max(x[kDistanceToClosestAnimal] - 0.5, 0.0) / 1.2)
                                 : 0.0;
  c[1] = Clamp(1.0 - 1.3 * child_near - 0.8 * animal_near - 0.1 * std::min(children, 2.0), -1, 1);
  // robot_direction: facing the closest human or the group.
  c[2] = humans > 0 ? (x[kRobotFacingClosestHuman] >= 0.5 || x[kRobotFacingGroup] >= 0.5 ? 0.8 : -0.6) : 0.0;
  // working_area: the circle's radius; arrow scenes have none.
  c[3] = x[kUsingCircle] >= 0.5 ? Clamp((x[kRobotWorkRadius] - 1.6) / 1.1, -1, 1) : 0.0;
  // robot_capability: the robot's size and arms.
  switch (scene.robot) {
    case core::Robot::kPr2: c[4] = 0.7; break;
    case core::Robot::kPepper: c[4] = 0.1; break;
    case core::Robot::kNao: c[4] = -0.7; break;
    case core::Robot::kUnspecified: c[4] = 0.0; break;
  }
  // robot_proximity: the nearest person or child.
  double d_min = d_human;
  if (children > 0 && Present(x[kDistanceToClosestChild])) d_min = std::min(d_min, x[kDistanceToClosestChild]);
  c[5] = anyone && Present(d_min) ? std::tanh((d_min - 1.6) / 1.0) : 1.0;
  // crowd: people, children and (half) animals in the room.
  c[6] = Clamp(1.0 - (humans + children + 0.5 * x[kNumberOfAnimals]) / 4.0, -1, 1);
  return c;
}

double UnclampedConsensus(const core::Labels& readings, int action_index) {
  double sum = 0;
  for (int k = 0; k < kCategories; ++k) sum += kSensitivity[action_index][k] * readings[k];
  return kOffset[action_index] + kGain[action_index] * sum;
}

double ConsensusScore(const core::Scene& scene, core::Action action) {
  const int a = ActionIndex(action);
  if (a < 0 || a >= kActions) return 3.0;
  return Clamp(UnclampedConsensus(SceneReadings(scene), a), 1.0, 5.0);
}

double ConsensusSensitivity(int action_index, int category_index) {
  return kSensitivity[action_index][category_index];
}

std::span<const double> ConsensusOffsets() { return kOffset; }
std::span<const double> ConsensusGains() { return kGain; }

}  // namespace grace::data
