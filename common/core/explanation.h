// The seven explanation categories (docs/METHOD.md 1.6) and how their labels are
// encoded and read back.
#pragma once

#include <array>
#include <span>
#include <string_view>
#include <vector>

#include "common/core/status.h"

namespace grace::core {

inline constexpr int kCategoryCount = 7;

// Index order is the model's input order. Numbers + 1 equal
// grace.v1.ExplanationCategory.
enum class Category {
  kHumanState = 0,
  kSafety = 1,
  kRobotDirection = 2,
  kWorkingArea = 3,
  kRobotCapability = 4,
  kRobotProximity = 5,
  kCrowd = 6,
};

struct CategorySpec {
  Category category;
  std::string_view key;       // "human_state"
  std::string_view positive;  // the +1 pole: "available"
  std::string_view negative;  // the -1 pole: "busy"
};

std::span<const CategorySpec, kCategoryCount> Categories();

// A short yes/no question a person can answer about one category, and the
// pole (+1 or -1) that "yes" means. Phrased the way people complain ("too
// close", "busy") so the yes answer is the one that changes scores.
struct CategoryQuestion {
  std::string_view text;
  int yes_pole;
};
CategoryQuestion QuestionFor(Category category);
StatusOr<Category> ParseCategory(std::string_view key);

// The value of an explanation that mentions nothing, and the E_noise input
// of the explanation-generation condition.
inline constexpr double kNeutralLabel = 0.5;

// A label v in {-1, 0, +1} is stored as (v + 1) / 2 in {0, 0.5, 1}.
inline double EncodeLabel(int v) { return (v + 1) / 2.0; }
// Back to -1 / 0 / +1 (nearest).
int DecodeLabel(double encoded);
// Labels must be finite and in [0, 1]; names the field and category.
Status ValidateLabels(std::span<const double> encoded, std::string_view field);

using Labels = std::array<double, kCategoryCount>;
inline Labels NeutralLabels() {
  Labels l;
  l.fill(kNeutralLabel);
  return l;
}

// How a generated explanation E' reads, per category.
struct CategoryReading {
  Category category;
  int pole;            // sign(E' - 0.5): +1, -1, or 0 at exactly 0.5
  double probability;  // max(E', 1 - E')
  double value;        // E'
};
// All seven, most likely first (furthest from 0.5; ties in category order).
std::vector<CategoryReading> ReadExplanation(std::span<const double, kCategoryCount> generated);

}  // namespace grace::core
