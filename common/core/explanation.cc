#include "common/core/explanation.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace grace::core {
namespace {

constexpr std::array<CategorySpec, kCategoryCount> kCategories{{
    {Category::kHumanState, "human_state", "available", "busy"},
    {Category::kSafety, "safety", "safe", "dangerous"},
    {Category::kRobotDirection, "robot_direction", "facing humans", "not facing humans"},
    {Category::kWorkingArea, "working_area", "big", "small"},
    {Category::kRobotCapability, "robot_capability", "capable", "incapable"},
    {Category::kRobotProximity, "robot_proximity", "far", "close"},
    {Category::kCrowd, "crowd", "empty", "crowded"},
}};

constexpr std::array<CategoryQuestion, kCategoryCount> kQuestions{{
    {"Are the people busy right now?", -1},
    {"Could what the robot does here be dangerous?", -1},
    {"Is the robot facing the people?", +1},
    {"Is the robot's working area small?", -1},
    {"Is the robot capable of doing this well?", +1},
    {"Is the robot too close to someone?", -1},
    {"Is the room crowded?", -1},
}};

}  // namespace

std::span<const CategorySpec, kCategoryCount> Categories() { return kCategories; }

CategoryQuestion QuestionFor(Category category) { return kQuestions[static_cast<size_t>(category)]; }

StatusOr<Category> ParseCategory(std::string_view key) {
  for (const auto& c : kCategories) {
    if (c.key == key) return c.category;
  }
  return InvalidArgument("unknown explanation category '" + std::string(key) + "'");
}

int DecodeLabel(double encoded) {
  if (encoded < 0.25) return -1;
  if (encoded > 0.75) return 1;
  return 0;
}

Status ValidateLabels(std::span<const double> encoded, std::string_view field) {
  if (encoded.size() != static_cast<size_t>(kCategoryCount)) {
    return InvalidArgument(std::string(field) + " has " + std::to_string(encoded.size()) +
                           " labels, expected " + std::to_string(kCategoryCount));
  }
  for (int i = 0; i < kCategoryCount; ++i) {
    const double v = encoded[i];
    if (!std::isfinite(v) || v < 0.0 || v > 1.0) {
      return InvalidArgument(std::string(field) + "[" + std::to_string(i) + "] (" +
                             std::string(kCategories[i].key) + ") is " + std::to_string(v) +
                             ", expected a value in [0, 1]");
    }
  }
  return Status::Ok();
}

std::vector<CategoryReading> ReadExplanation(std::span<const double, kCategoryCount> e) {
  std::vector<CategoryReading> out;
  out.reserve(kCategoryCount);
  for (int i = 0; i < kCategoryCount; ++i) {
    const double v = e[i];
    const int pole = v > kNeutralLabel ? 1 : (v < kNeutralLabel ? -1 : 0);
    out.push_back({kCategories[i].category, pole, std::max(v, 1.0 - v), v});
  }
  std::stable_sort(out.begin(), out.end(), [](const CategoryReading& a, const CategoryReading& b) {
    return std::abs(a.value - kNeutralLabel) > std::abs(b.value - kNeutralLabel);
  });
  return out;
}

}  // namespace grace::core
