// The scene schema: MANNERS-DB's 29 features, robots, actions and dataset
// kinds. Everything that names a feature, robot or action goes through here.
#pragma once

#include <array>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/core/status.h"

namespace grace::core {

inline constexpr int kSceneFeatureCount = 29;
inline constexpr int kRobotCount = 3;
// Model inputs for MANNERS-DB+: 29 features + robot one-hot.
inline constexpr int kSceneFeatureCountWithRobot = kSceneFeatureCount + kRobotCount;
// MANNERS-DB encodes "no such person / animal" as these values.
inline constexpr double kAbsentDistance = 50.0;
inline constexpr double kAbsentDirection = 1000.0;

enum class FeatureKind {
  kFlag,       // 0 or 1
  kCount,      // whole number
  kDistance,   // metres, or kAbsentDistance
  kDirection,  // degrees in [0, 360], or kAbsentDirection
  kRadius,     // metres (work radius 0 in arrow scenes), or kAbsentDistance
};

struct FeatureSpec {
  std::string_view column;  // MANNERS-DB CSV column name
  std::string_view key;     // snake_case API name
  FeatureKind kind;
  double min;  // valid range, sentinels aside
  double max;
};

// The 29 features in MANNERS-DB column order.
std::span<const FeatureSpec, kSceneFeatureCount> SceneFeatures();
// Index of a feature by CSV column name or snake_case key.
std::optional<int> FeatureIndex(std::string_view column_or_key);
inline constexpr int kUsingCircleIndex = 0;
inline constexpr int kUsingArrowIndex = 1;

// Numbers equal grace.v1.Robot.
enum class Robot { kUnspecified = 0, kPepper = 1, kNao = 2, kPr2 = 3 };
std::span<const Robot, kRobotCount> Robots();
// "pepper", "nao", "pr2" ("" for kUnspecified).
std::string_view RobotName(Robot robot);
// Display form for prompts: "Pepper", "NAO", "PR2".
std::string_view RobotDisplayName(Robot robot);
// Accepts the names above in any case.
StatusOr<Robot> ParseRobot(std::string_view name);

// Numbers equal grace.v1.Action.
enum class Action {
  kUnspecified = 0,
  kVacuumCleaning = 1,
  kMoppingTheFloor = 2,
  kCarryWarmFood = 3,
  kCarryColdFood = 4,
  kCarryDrinks = 5,
  kCarrySmallObjects = 6,
  kCarryBigObjects = 7,
  kCleaning = 8,
  kStartingConversation = 9,
};
inline constexpr int kActionCount = 9;
std::span<const Action, kActionCount> AllActions();
// snake_case key: "vacuum_cleaning", ..., "starting_conversation".
std::string_view ActionKey(Action action);
// MANNERS-DB column name; the last two both map to the 8th column.
std::string_view ActionColumn(Action action);
// The one action parser every tool and service uses. Accepts, in any case:
// the key ("carry_drinks"), the key with spaces or hyphens ("carry drinks"),
// the enum-style name ("ACTION_CARRY_DRINKS"), the MANNERS-DB column
// ("Carry small objects (plates, toys)") and the names of MANNERS-DB's
// shared 8th column, as the result files ("Cleaning (Picking up stuff) /
// Starting conversation") and `grace data inspect`
// ("cleaning_or_starting_conversation") write it. That column means
// cleaning in circle scenes and starting_conversation in arrow scenes, so
// it is resolved by `using_circle` when the caller knows the scene, and is
// INVALID_ARGUMENT saying so when it does not.
StatusOr<Action> ParseAction(std::string_view name, std::optional<bool> using_circle = std::nullopt);
// True for the two names of MANNERS-DB's shared 8th column.
bool IsSharedSlotName(std::string_view name);

enum class DatasetKind {
  kMannersDb,      // 8 action slots, no robot
  kMannersDbPlus,  // 9 action slots, robot one-hot
};
std::string_view DatasetKindName(DatasetKind kind);
// Score slots per annotation: 8 or 9.
int ActionSlotCount(DatasetKind kind);
// Slot s of a scene means this action. In MANNERS-DB slot 7 is cleaning in
// circle scenes and starting a conversation in arrow scenes.
Action SlotAction(DatasetKind kind, int slot, bool using_circle);
// The actions of a scene, slot order.
std::vector<Action> SceneActions(DatasetKind kind, bool using_circle);
// Slot of an action in a scene, or nullopt if the scene has no such action.
std::optional<int> ActionSlot(DatasetKind kind, Action action, bool using_circle);

struct Scene {
  std::string id;
  Robot robot = Robot::kUnspecified;
  std::array<double, kSceneFeatureCount> features{};

  bool using_circle() const { return features[kUsingCircleIndex] >= 0.5; }
};

// The dataset kind a scene belongs to: a scene that names a robot is a
// MANNERS-DB+ scene (9 actions, robot one-hot), one without is MANNERS-DB.
DatasetKind KindOf(const Scene& scene);
// MANNERS-DB for MANNERS-DB+ and the other way round.
DatasetKind OtherKind(DatasetKind kind);

// Model input vector: 29 features, plus the robot one-hot for MANNERS-DB+.
std::vector<double> ModelFeatures(const Scene& scene, DatasetKind kind);
int ModelFeatureCount(DatasetKind kind);

// Checks every feature (finite, in range, flags 0/1, counts whole,
// circle XOR arrow). The message names `field` ("scenes[3].features") and
// the feature and value.
Status ValidateScene(const Scene& scene, std::string_view field = "scene");
// Builds a Scene from a feature list; wrong count is INVALID_ARGUMENT.
StatusOr<Scene> SceneFromFeatures(std::string id, Robot robot, std::span<const double> features,
                                  std::string_view field = "scene.features");
// Human or model score in 1..5, finite.
Status ValidateScore(double score, std::string_view field);

}  // namespace grace::core
