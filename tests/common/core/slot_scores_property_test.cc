// Property tests of the slot-indexed score vector and the action <-> slot
// mapping: for many seeded random scenes and score subsets, the mapping is a
// bijection between the scene's actions and its slots that agrees with
// core::SlotAction / core::ActionSlot, setting by action or by slot reads back
// the same value in the same place, actions the scene lacks set nothing, and
// FirstMissing names the first unset action.
#include <gtest/gtest.h>

#include <random>
#include <set>

#include "common/core/slot_scores.h"
#include "tests/common/core/random_scene.h"

namespace grace::core {
namespace {

using proptest::PropertySeed;
using proptest::RandomScene;

constexpr int kCases = 2000;

TEST(SlotScoresProperty, MappingIsABijectionAgreeingWithTheSchema) {
  std::mt19937_64 rng(PropertySeed());
  for (int c = 0; c < kCases; ++c) {
    SCOPED_TRACE("seed " + std::to_string(PropertySeed()) + " case " + std::to_string(c));
    const Scene scene = RandomScene(rng);
    const SlotScores scores = SlotScores::For(scene);
    const DatasetKind kind = KindOf(scene);
    ASSERT_EQ(scores.size(), ActionSlotCount(kind));
    ASSERT_EQ(scores.actions(), SceneActions(kind, scene.using_circle()));
    std::set<Action> seen;
    for (int s = 0; s < scores.size(); ++s) {
      const Action a = scores.action(s);
      EXPECT_EQ(a, SlotAction(kind, s, scene.using_circle()));
      EXPECT_TRUE(seen.insert(a).second) << "slot " << s << " repeats an action";
      ASSERT_TRUE(scores.slot(a).has_value());
      EXPECT_EQ(*scores.slot(a), s);
      EXPECT_FALSE(scores.has(s));
    }
    for (Action a : AllActions()) {
      EXPECT_EQ(scores.slot(a), ActionSlot(kind, a, scene.using_circle())) << ActionKey(a);
      EXPECT_EQ(scores.slot(a).has_value(), seen.count(a) == 1) << ActionKey(a);
    }
    EXPECT_FALSE(scores.slot(Action::kUnspecified).has_value());
  }
}

TEST(SlotScoresProperty, SetByActionOrSlotReadsBackAndFirstMissingIsTheFirstGap) {
  std::mt19937_64 rng(PropertySeed() + 1);
  for (int c = 0; c < kCases; ++c) {
    SCOPED_TRACE("seed " + std::to_string(PropertySeed() + 1) + " case " + std::to_string(c));
    const Scene scene = RandomScene(rng);
    SlotScores scores = SlotScores::For(scene);
    // A random subset of all nine actions, each with a random score, set by
    // action or by slot at random; what the scene lacks must be refused.
    std::vector<std::optional<double>> want(scores.size());
    for (Action a : AllActions()) {
      if (rng() % 3 == 0) continue;
      const double v = std::uniform_real_distribution<double>(1.0, 5.0)(rng);
      const std::optional<int> slot = scores.slot(a);
      if (!slot) {
        EXPECT_FALSE(scores.Set(a, v)) << ActionKey(a);
        EXPECT_FALSE(scores.Get(a).has_value());
        continue;
      }
      if (rng() % 2) {
        EXPECT_TRUE(scores.Set(a, v));
      } else {
        scores.Set(*slot, v);
      }
      want[*slot] = v;
    }
    std::optional<Action> first_gap;
    for (int s = 0; s < scores.size(); ++s) {
      EXPECT_EQ(scores.has(s), want[s].has_value()) << "slot " << s;
      EXPECT_EQ(scores[s], want[s].value_or(0.0)) << "slot " << s;
      EXPECT_EQ(scores.Get(scores.action(s)), want[s]) << "slot " << s;
      if (!want[s] && !first_gap) first_gap = scores.action(s);
    }
    EXPECT_EQ(scores.FirstMissing(), first_gap);
    // FirstMissing over a shuffled list of the scene's actions: the first of
    // that order without a value.
    std::vector<Action> order = scores.actions();
    std::shuffle(order.begin(), order.end(), rng);
    std::optional<Action> first_in_order;
    for (Action a : order) {
      if (!want[*scores.slot(a)]) {
        first_in_order = a;
        break;
      }
    }
    EXPECT_EQ(scores.FirstMissing(order), first_in_order);
  }
}

}  // namespace
}  // namespace grace::core
