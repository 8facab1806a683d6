// Property tests of the score lists <-> core::SlotScores: for many seeded
// random scenes, a full score set written as the API list, shuffled, sent
// over the wire and read back (strictly, by scene or by model kind) is the
// same vector; a subset written for chosen actions and read as a backend's
// answer sets exactly those slots.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "common/api/scores.h"
#include "tests/common/core/random_scene.h"

namespace grace::api {
namespace {

using core::proptest::PropertySeed;
using core::proptest::RandomScene;

constexpr int kCases = 2000;

// A score in 1..5: whole (as people answer) or any double (as models do).
double RandomScore(std::mt19937_64& rng) {
  if (rng() % 2) return 1.0 + static_cast<double>(rng() % 5);
  return std::uniform_real_distribution<double>(1.0, 5.0)(rng);
}

// Each score through its wire bytes (the list is a repeated field of these).
ActionScores Wire(const ActionScores& scores) {
  ActionScores back;
  for (const auto& score : scores) EXPECT_TRUE(back.Add()->ParseFromString(score.SerializeAsString()));
  return back;
}

TEST(ScoresProperty, FullScoreSetsRoundTripInAnyOrder) {
  std::mt19937_64 rng(PropertySeed());
  for (int c = 0; c < kCases; ++c) {
    SCOPED_TRACE("seed " + std::to_string(PropertySeed()) + " case " + std::to_string(c));
    const core::Scene scene = RandomScene(rng);
    core::SlotScores scores = core::SlotScores::For(scene);
    for (int s = 0; s < scores.size(); ++s) scores.Set(s, RandomScore(rng));
    ActionScores list;
    SlotScoresToProto(scores, &list);
    ASSERT_EQ(list.size(), scores.size());
    std::shuffle(list.begin(), list.end(), rng);
    const ActionScores wire = Wire(list);
    auto by_scene = SlotScoresFromProto(wire, scene, "human_scores");
    auto by_kind = SlotScoresFromProto(wire, core::KindOf(scene), "human_scores");
    ASSERT_TRUE(by_scene.ok()) << by_scene.status().ToString();
    ASSERT_TRUE(by_kind.ok()) << by_kind.status().ToString();
    // Read by kind, a MANNERS-DB scene's circle/arrow type comes from its
    // 8th slot's action (cleaning or starting a conversation).
    if (core::KindOf(scene) == core::DatasetKind::kMannersDb) {
      EXPECT_EQ(by_kind->using_circle(), scene.using_circle());
    }
    for (int s = 0; s < scores.size(); ++s) {
      ASSERT_TRUE(by_scene->has(s)) << s;
      EXPECT_EQ((*by_scene)[s], scores[s]) << s;
      EXPECT_EQ(by_scene->action(s), scores.action(s)) << s;
      ASSERT_TRUE(by_kind->has(s)) << s;
      EXPECT_EQ((*by_kind)[s], scores[s]) << s;
    }
    // Read as a backend answer: the same.
    core::SlotScores answered = core::SlotScores::For(scene);
    ReadAnsweredScores(wire, &answered);
    for (int s = 0; s < scores.size(); ++s) EXPECT_EQ(answered.Get(scores.action(s)), scores[s]) << s;
  }
}

TEST(ScoresProperty, ChosenActionsAreWrittenInOrderAndReadBackAlone) {
  std::mt19937_64 rng(PropertySeed() + 1);
  for (int c = 0; c < kCases; ++c) {
    SCOPED_TRACE("seed " + std::to_string(PropertySeed() + 1) + " case " + std::to_string(c));
    const core::Scene scene = RandomScene(rng);
    core::SlotScores scores = core::SlotScores::For(scene);
    for (int s = 0; s < scores.size(); ++s) scores.Set(s, RandomScore(rng));
    std::vector<core::Action> chosen = scores.actions();
    std::shuffle(chosen.begin(), chosen.end(), rng);
    chosen.resize(1 + rng() % chosen.size());
    // The request form of the same choice: accepted, in the order given.
    google::protobuf::RepeatedField<int> asked;
    for (core::Action a : chosen) asked.Add(static_cast<int>(a));
    auto read_actions = SceneActionsFromProto(asked, scene, "actions");
    ASSERT_TRUE(read_actions.ok()) << read_actions.status().ToString();
    EXPECT_EQ(*read_actions, chosen);

    ActionScores list;
    SlotScoresToProto(scores, chosen, &list);
    ASSERT_EQ(list.size(), static_cast<int>(chosen.size()));
    for (size_t i = 0; i < chosen.size(); ++i) {
      EXPECT_EQ(list[i].action(), static_cast<grace::v1::Action>(chosen[i])) << i;
    }
    core::SlotScores answered = core::SlotScores::For(scene);
    ReadAnsweredScores(Wire(list), &answered);
    for (core::Action a : scores.actions()) {
      const bool was_chosen = std::find(chosen.begin(), chosen.end(), a) != chosen.end();
      EXPECT_EQ(answered.Get(a), was_chosen ? scores.Get(a) : std::nullopt) << core::ActionKey(a);
    }
    // A strict read of a partial list is refused, naming the missing action.
    if (chosen.size() < static_cast<size_t>(scores.size())) {
      auto strict = SlotScoresFromProto(list, scene, "human_scores");
      EXPECT_FALSE(strict.ok());
    }
  }
}

}  // namespace
}  // namespace grace::api
