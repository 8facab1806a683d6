#include "common/core/schema.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>

namespace grace::core {
namespace {

using K = FeatureKind;
// Ranges are generous physical bounds, not the observed MANNERS-DB extremes,
// so that a real robot's scene is not rejected for being unusual.
constexpr std::array<FeatureSpec, kSceneFeatureCount> kFeatures{{
    {"Using circle", "using_circle", K::kFlag, 0, 1},
    {"Using arrow", "using_arrow", K::kFlag, 0, 1},
    {"Number of people", "number_of_people", K::kCount, 0, 100},
    {"Number of people in group", "number_of_people_in_group", K::kCount, 0, 100},
    {"Group radius", "group_radius", K::kDistance, 0, kAbsentDistance},
    {"Distance to group", "distance_to_group", K::kDistance, 0, kAbsentDistance},
    {"Robot within group?", "robot_within_group", K::kFlag, 0, 1},
    {"Robot facing group?", "robot_facing_group", K::kFlag, 0, 1},
    {"Robot work radius", "robot_work_radius", K::kRadius, 0, kAbsentDistance},
    {"Distance to closest human", "distance_to_closest_human", K::kDistance, 0, kAbsentDistance},
    {"Distance to 2nd closest human", "distance_to_2nd_closest_human", K::kDistance, 0, kAbsentDistance},
    {"Distance to 3rd closest human", "distance_to_3rd_closest_human", K::kDistance, 0, kAbsentDistance},
    {"Direction to closest human", "direction_to_closest_human", K::kDirection, 0, 360},
    {"Direction to 2nd closest human", "direction_to_2nd_closest_human", K::kDirection, 0, 360},
    {"Direction to 3rd closest human", "direction_to_3rd_closest_human", K::kDirection, 0, 360},
    {"Direction from closest human to robot", "direction_from_closest_human_to_robot", K::kDirection, 0, 360},
    {"Robot facing closest human?", "robot_facing_closest_human", K::kFlag, 0, 1},
    {"Robot facing 2nd closest human?", "robot_facing_2nd_closest_human", K::kFlag, 0, 1},
    {"Robot facing 3rd closest human?", "robot_facing_3rd_closest_human", K::kFlag, 0, 1},
    {"Closest human facing robot?", "closest_human_facing_robot", K::kFlag, 0, 1},
    {"2nd closest human facing robot?", "2nd_closest_human_facing_robot", K::kFlag, 0, 1},
    {"3d closest human facing robot?", "3rd_closest_human_facing_robot", K::kFlag, 0, 1},
    {"Number of children", "number_of_children", K::kCount, 0, 100},
    {"Distance to closest child", "distance_to_closest_child", K::kDistance, 0, kAbsentDistance},
    {"Number of animals", "number_of_animals", K::kCount, 0, 100},
    {"Distance to closest animal", "distance_to_closest_animal", K::kDistance, 0, kAbsentDistance},
    {"Number of people sitting/laying in sofa?", "number_of_people_on_sofa", K::kCount, 0, 100},
    {"Music playing?", "music_playing", K::kFlag, 0, 1},
    {"Number of agents in scene", "number_of_agents_in_scene", K::kCount, 0, 200},
}};

constexpr std::array<Robot, kRobotCount> kRobots{Robot::kPepper, Robot::kNao, Robot::kPr2};

constexpr std::array<Action, kActionCount> kActions{
    Action::kVacuumCleaning,   Action::kMoppingTheFloor,   Action::kCarryWarmFood,
    Action::kCarryColdFood,    Action::kCarryDrinks,       Action::kCarrySmallObjects,
    Action::kCarryBigObjects,  Action::kCleaning,          Action::kStartingConversation};

std::string Lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return std::tolower(c); });
  return out;
}

std::string FormatValue(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

}  // namespace

std::span<const FeatureSpec, kSceneFeatureCount> SceneFeatures() { return kFeatures; }

std::optional<int> FeatureIndex(std::string_view name) {
  for (int i = 0; i < kSceneFeatureCount; ++i) {
    if (kFeatures[i].column == name || kFeatures[i].key == name) return i;
  }
  return std::nullopt;
}

std::span<const Robot, kRobotCount> Robots() { return kRobots; }

std::string_view RobotName(Robot robot) {
  switch (robot) {
    case Robot::kPepper: return "pepper";
    case Robot::kNao: return "nao";
    case Robot::kPr2: return "pr2";
    case Robot::kUnspecified: break;
  }
  return "";
}

std::string_view RobotDisplayName(Robot robot) {
  switch (robot) {
    case Robot::kPepper: return "Pepper";
    case Robot::kNao: return "NAO";
    case Robot::kPr2: return "PR2";
    case Robot::kUnspecified: break;
  }
  return "";
}

StatusOr<Robot> ParseRobot(std::string_view name) {
  std::string n = Lower(name);
  if (n.rfind("robot_", 0) == 0) n = n.substr(6);
  if (n.empty() || n == "none" || n == "unspecified") return Robot::kUnspecified;
  for (Robot r : kRobots) {
    if (n == RobotName(r)) return r;
  }
  return InvalidArgument("unknown robot '" + std::string(name) + "' (expected pepper, nao or pr2)");
}

std::span<const Action, kActionCount> AllActions() { return kActions; }

std::string_view ActionKey(Action action) {
  switch (action) {
    case Action::kVacuumCleaning: return "vacuum_cleaning";
    case Action::kMoppingTheFloor: return "mopping_the_floor";
    case Action::kCarryWarmFood: return "carry_warm_food";
    case Action::kCarryColdFood: return "carry_cold_food";
    case Action::kCarryDrinks: return "carry_drinks";
    case Action::kCarrySmallObjects: return "carry_small_objects";
    case Action::kCarryBigObjects: return "carry_big_objects";
    case Action::kCleaning: return "cleaning";
    case Action::kStartingConversation: return "starting_conversation";
    case Action::kUnspecified: break;
  }
  return "unspecified";
}

std::string_view ActionColumn(Action action) {
  switch (action) {
    case Action::kVacuumCleaning: return "Vacuum cleaning";
    case Action::kMoppingTheFloor: return "Mopping the floor";
    case Action::kCarryWarmFood: return "Carry warm food";
    case Action::kCarryColdFood: return "Carry cold food";
    case Action::kCarryDrinks: return "Carry drinks";
    case Action::kCarrySmallObjects: return "Carry small objects (plates, toys)";
    case Action::kCarryBigObjects: return "Carry big objects (tables, chairs)";
    case Action::kCleaning:
    case Action::kStartingConversation: return "Cleaning (Picking up stuff) / Starting conversation";
    case Action::kUnspecified: break;
  }
  return "";
}

namespace {

// Lower case, with spaces and hyphens as underscores: "Carry drinks" and
// "carry-drinks" read as "carry_drinks".
std::string ActionNameKey(std::string_view name) {
  std::string n = Lower(name);
  while (!n.empty() && n.back() == ' ') n.pop_back();
  while (!n.empty() && n.front() == ' ') n.erase(n.begin());
  for (char& c : n) {
    if (c == ' ' || c == '-') c = '_';
  }
  if (n.rfind("action_", 0) == 0) n = n.substr(7);
  return n;
}

}  // namespace

bool IsSharedSlotName(std::string_view name) {
  const std::string n = ActionNameKey(name);
  return n == "cleaning_or_starting_conversation" || n == ActionNameKey(ActionColumn(Action::kCleaning));
}

StatusOr<Action> ParseAction(std::string_view name, std::optional<bool> using_circle) {
  const std::string n = ActionNameKey(name);
  for (Action a : kActions) {
    if (n == ActionKey(a)) return a;
  }
  if (IsSharedSlotName(name)) {
    if (using_circle) return *using_circle ? Action::kCleaning : Action::kStartingConversation;
    return InvalidArgument("action '" + std::string(name) +
                           "' is MANNERS-DB's shared 8th column: cleaning in circle scenes, "
                           "starting_conversation in arrow scenes; there is no scene here to resolve it, so name "
                           "one of the two");
  }
  for (Action a : kActions) {
    if (n == ActionNameKey(ActionColumn(a))) return a;
  }
  std::string known;
  for (Action a : kActions) known += (known.empty() ? "" : ", ") + std::string(ActionKey(a));
  return InvalidArgument("unknown action '" + std::string(name) + "' (expected one of " + known +
                         ", a MANNERS-DB column name, or cleaning_or_starting_conversation with a scene)");
}

std::string_view DatasetKindName(DatasetKind kind) {
  return kind == DatasetKind::kMannersDb ? "manners-db" : "manners-db-plus";
}

int ActionSlotCount(DatasetKind kind) { return kind == DatasetKind::kMannersDb ? 8 : 9; }

Action SlotAction(DatasetKind kind, int slot, bool using_circle) {
  if (slot < 0 || slot >= ActionSlotCount(kind)) return Action::kUnspecified;
  if (kind == DatasetKind::kMannersDb && slot == 7) {
    return using_circle ? Action::kCleaning : Action::kStartingConversation;
  }
  return kActions[slot];
}

std::vector<Action> SceneActions(DatasetKind kind, bool using_circle) {
  std::vector<Action> out;
  for (int s = 0; s < ActionSlotCount(kind); ++s) out.push_back(SlotAction(kind, s, using_circle));
  return out;
}

std::optional<int> ActionSlot(DatasetKind kind, Action action, bool using_circle) {
  for (int s = 0; s < ActionSlotCount(kind); ++s) {
    if (SlotAction(kind, s, using_circle) == action) return s;
  }
  return std::nullopt;
}

int ModelFeatureCount(DatasetKind kind) {
  return kind == DatasetKind::kMannersDb ? kSceneFeatureCount : kSceneFeatureCountWithRobot;
}

std::vector<double> ModelFeatures(const Scene& scene, DatasetKind kind) {
  std::vector<double> x(scene.features.begin(), scene.features.end());
  if (kind == DatasetKind::kMannersDbPlus) {
    for (Robot r : kRobots) x.push_back(scene.robot == r ? 1.0 : 0.0);
  }
  return x;
}

Status ValidateScene(const Scene& scene, std::string_view field) {
  const std::string f(field);
  for (int i = 0; i < kSceneFeatureCount; ++i) {
    const FeatureSpec& spec = kFeatures[i];
    const double v = scene.features[i];
    // Built only for a message: every service validates every scene it gets.
    const auto where = [&] { return f + ".features[" + std::to_string(i) + "] (" + std::string(spec.key) + ")"; };
    if (!std::isfinite(v)) return InvalidArgument(where() + " is " + FormatValue(v) + ", expected a finite number");
    const bool sentinel = (spec.kind == K::kDirection && v == kAbsentDirection) ||
                          ((spec.kind == K::kDistance || spec.kind == K::kRadius) && v == kAbsentDistance);
    if (sentinel) continue;
    if (v < spec.min || v > spec.max) {
      std::string range = "[" + FormatValue(spec.min) + ", " + FormatValue(spec.max) + "]";
      if (spec.kind == K::kDirection) range += " or " + FormatValue(kAbsentDirection) + " (absent)";
      return InvalidArgument(where() + " is " + FormatValue(v) + ", expected " + range);
    }
    if ((spec.kind == K::kFlag || spec.kind == K::kCount) && v != std::floor(v)) {
      return InvalidArgument(where() + " is " + FormatValue(v) + ", expected a whole number");
    }
  }
  if (scene.features[kUsingCircleIndex] + scene.features[kUsingArrowIndex] != 1.0) {
    return InvalidArgument(f + ".features: exactly one of using_circle (" +
                           FormatValue(scene.features[kUsingCircleIndex]) + ") and using_arrow (" +
                           FormatValue(scene.features[kUsingArrowIndex]) + ") must be 1");
  }
  return Status::Ok();
}

StatusOr<Scene> SceneFromFeatures(std::string id, Robot robot, std::span<const double> features,
                                  std::string_view field) {
  if (features.size() != static_cast<size_t>(kSceneFeatureCount)) {
    return InvalidArgument(std::string(field) + " has " + std::to_string(features.size()) +
                           " values, expected " + std::to_string(kSceneFeatureCount));
  }
  Scene s;
  s.id = std::move(id);
  s.robot = robot;
  std::copy(features.begin(), features.end(), s.features.begin());
  return s;
}

Status ValidateScore(double score, std::string_view field) {
  if (!std::isfinite(score) || score < 1.0 || score > 5.0) {
    return InvalidArgument(std::string(field) + " is " + FormatValue(score) + ", expected a score in 1..5");
  }
  return Status::Ok();
}

DatasetKind KindOf(const Scene& scene) {
  return scene.robot == Robot::kUnspecified ? DatasetKind::kMannersDb : DatasetKind::kMannersDbPlus;
}

DatasetKind OtherKind(DatasetKind kind) {
  return kind == DatasetKind::kMannersDb ? DatasetKind::kMannersDbPlus : DatasetKind::kMannersDb;
}

}  // namespace grace::core
