#include "common/api/scores.h"

#include "common/api/convert.h"

#include <cmath>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace grace::api {
namespace {

using ::testing::HasSubstr;

core::Scene SceneOf(core::Robot robot, bool circle) {
  core::Scene scene;
  scene.id = "s1";
  scene.robot = robot;
  scene.features[core::kUsingCircleIndex] = circle ? 1 : 0;
  scene.features[core::kUsingArrowIndex] = circle ? 0 : 1;
  return scene;
}

// One score per action, in the order given.
ActionScores Scores(const std::vector<core::Action>& actions) {
  ActionScores out;
  for (size_t i = 0; i < actions.size(); ++i) {
    auto* s = out.Add();
    s->set_action(ActionToProto(actions[i]));
    s->set_score(1.0 + 0.5 * static_cast<double>(i));
  }
  return out;
}

std::vector<core::Action> Reversed(std::vector<core::Action> v) { return {v.rbegin(), v.rend()}; }

TEST(SlotScoresFromProtoForScene, ReadsAnyOrderIntoSlotOrder) {
  const core::Scene arrow = SceneOf(core::Robot::kUnspecified, false);
  const auto actions = core::SceneActions(core::DatasetKind::kMannersDb, false);
  auto scores = SlotScoresFromProto(Scores(Reversed(actions)), arrow, "human_scores");
  ASSERT_TRUE(scores.ok()) << scores.status().ToString();
  EXPECT_EQ(scores->size(), 8);
  EXPECT_FALSE(scores->using_circle());
  EXPECT_EQ(scores->Get(core::Action::kStartingConversation), 1.0);  // given first
  EXPECT_EQ(scores->Get(core::Action::kVacuumCleaning), 4.5);        // given last
  ActionScores back;
  SlotScoresToProto(*scores, &back);
  ASSERT_EQ(back.size(), 8);
  EXPECT_EQ(back[0].action(), grace::v1::ACTION_VACUUM_CLEANING);
  EXPECT_DOUBLE_EQ(back[0].score(), 4.5);
  EXPECT_EQ(back[7].action(), grace::v1::ACTION_STARTING_CONVERSATION);
}

TEST(SlotScoresFromProtoForScene, MessagesNameTheField) {
  const core::Scene arrow = SceneOf(core::Robot::kUnspecified, false);
  const auto actions = core::SceneActions(core::DatasetKind::kMannersDb, false);
  struct Case {
    std::vector<core::Action> actions;
    double bad_score;  // set on entry 3 when not 0
    std::string message;
  };
  std::vector<core::Action> with_cleaning = actions;
  with_cleaning[0] = core::Action::kCleaning;
  std::vector<core::Action> twice = actions;
  twice[5] = core::Action::kCarryDrinks;
  std::vector<core::Action> short_list(actions.begin() + 1, actions.end());
  const std::vector<Case> cases = {
      {with_cleaning, 0, "human_scores[0].action is ACTION_CLEANING, which this arrow manners-db scene does not have"},
      {twice, 0, "human_scores[5].action ACTION_CARRY_DRINKS is given twice (also at human_scores[4])"},
      {actions, 7, "human_scores[3].score is 7, expected a score in 1..5"},
      {short_list, 0, "human_scores is missing ACTION_VACUUM_CLEANING; give one score for each of the scene's 8 "
                      "actions"},
  };
  for (const Case& c : cases) {
    ActionScores scores = Scores(c.actions);
    if (c.bad_score != 0) scores[3].set_score(c.bad_score);
    auto read = SlotScoresFromProto(scores, arrow, "human_scores");
    ASSERT_FALSE(read.ok()) << c.message;
    EXPECT_EQ(read.status().code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(read.status().message(), c.message);
  }
  ActionScores unspecified = Scores(actions);
  unspecified[2].set_action(grace::v1::ACTION_UNSPECIFIED);
  auto read = SlotScoresFromProto(unspecified, arrow, "human_scores");
  ASSERT_FALSE(read.ok());
  EXPECT_EQ(read.status().message(), "human_scores[2].action is ACTION_UNSPECIFIED, expected an action");
}

// The autoencoder's rules (formerly the autoencoder service's own reader), message for
// message.
TEST(SlotScoresFromProtoForModel, ReadsEitherSceneTypeAndSaysWhichItWas) {
  const auto arrow = core::SceneActions(core::DatasetKind::kMannersDb, false);
  auto scores = SlotScoresFromProto(Scores(Reversed(arrow)), core::DatasetKind::kMannersDb, "items[0].llm_scores");
  ASSERT_TRUE(scores.ok()) << scores.status().ToString();
  EXPECT_FALSE(scores->using_circle());
  EXPECT_EQ(scores->action(7), core::Action::kStartingConversation);
  EXPECT_DOUBLE_EQ((*scores)[7], 1.0);
  const auto circle = core::SceneActions(core::DatasetKind::kMannersDb, true);
  scores = SlotScoresFromProto(Scores(circle), core::DatasetKind::kMannersDb, "items[0].llm_scores");
  ASSERT_TRUE(scores.ok());
  EXPECT_TRUE(scores->using_circle());
  const auto plus = core::SceneActions(core::DatasetKind::kMannersDbPlus, true);
  scores = SlotScoresFromProto(Scores(plus), core::DatasetKind::kMannersDbPlus, "items[0].llm_scores");
  ASSERT_TRUE(scores.ok());
  EXPECT_EQ(scores->size(), 9);
}

TEST(SlotScoresFromProtoForModel, TheOtherKindsSceneIsAFailedPrecondition) {
  const auto plus = core::SceneActions(core::DatasetKind::kMannersDbPlus, true);
  auto read = SlotScoresFromProto(Scores(plus), core::DatasetKind::kMannersDb, "items[1].llm_scores");
  ASSERT_FALSE(read.ok());
  EXPECT_EQ(read.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(read.status().message(),
            "items[1].llm_scores has the 9 actions of a manners-db-plus scene, but the loaded autoencoder serves "
            "manners-db scenes (8 actions); serve an autoencoder trained for manners-db-plus scenes (grace up --data "
            "real trains one for manners-db, --data twin for manners-db-plus)");
  const auto arrow = core::SceneActions(core::DatasetKind::kMannersDb, false);
  read = SlotScoresFromProto(Scores(arrow), core::DatasetKind::kMannersDbPlus, "x");
  ASSERT_FALSE(read.ok());
  EXPECT_EQ(read.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(read.status().message(), HasSubstr("x has the 8 actions of a manners-db scene"));
}

TEST(SlotScoresFromProtoForModel, MessagesNameTheField) {
  const auto circle = core::SceneActions(core::DatasetKind::kMannersDb, true);
  struct Case {
    std::vector<core::Action> actions;
    std::string message;
  };
  std::vector<core::Action> both = circle;
  both[1] = core::Action::kStartingConversation;
  std::vector<core::Action> twice = circle;
  twice[2] = core::Action::kCarryDrinks;
  std::vector<core::Action> no_eighth(circle.begin(), circle.end() - 1);
  const std::vector<Case> cases = {
      {both, "s[7].action ACTION_CLEANING and s[1].action ACTION_STARTING_CONVERSATION fill the same manners-db "
             "slot; give the one the scene has"},
      {twice, "s[4].action ACTION_CARRY_DRINKS is given twice (also at s[2])"},
      {no_eighth, "s is missing ACTION_CLEANING (circle scenes) or ACTION_STARTING_CONVERSATION (arrow scenes); "
                  "this manners-db model needs one score for each of its 8 actions"},
  };
  for (const Case& c : cases) {
    auto read = SlotScoresFromProto(Scores(c.actions), core::DatasetKind::kMannersDb, "s");
    ASSERT_FALSE(read.ok()) << c.message;
    EXPECT_EQ(read.status().code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(read.status().message(), c.message);
  }
}

TEST(SceneActionsFromProto, KeepsTheOrderAndNamesTheField) {
  const core::Scene circle = SceneOf(core::Robot::kUnspecified, true);
  google::protobuf::RepeatedField<int> asked;
  asked.Add(grace::v1::ACTION_CARRY_DRINKS);
  asked.Add(grace::v1::ACTION_CLEANING);
  auto actions = SceneActionsFromProto(asked, circle, "actions");
  ASSERT_TRUE(actions.ok());
  EXPECT_EQ(*actions, (std::vector<core::Action>{core::Action::kCarryDrinks, core::Action::kCleaning}));
  asked.Add(grace::v1::ACTION_CARRY_DRINKS);
  actions = SceneActionsFromProto(asked, circle, "actions");
  ASSERT_FALSE(actions.ok());
  EXPECT_EQ(actions.status().message(), "actions[2] ACTION_CARRY_DRINKS is given twice");
  asked.Set(2, grace::v1::ACTION_STARTING_CONVERSATION);
  actions = SceneActionsFromProto(asked, circle, "actions");
  ASSERT_FALSE(actions.ok());
  EXPECT_EQ(actions.status().message(),
            "actions[2] is ACTION_STARTING_CONVERSATION, which this circle manners-db scene does not have");
  asked.Set(2, 12);
  actions = SceneActionsFromProto(asked, circle, "actions");
  ASSERT_FALSE(actions.ok());
  EXPECT_EQ(actions.status().message(), "actions[2] is 12, not a known action");
}

TEST(SlotScoresToProto, WritesTheAskedActionsInTheOrderAsked) {
  core::SlotScores scores(core::DatasetKind::kMannersDbPlus, true);
  scores.Set(core::Action::kCarryDrinks, 2.5);
  scores.Set(core::Action::kVacuumCleaning, 4.0);
  ActionScores out;
  const std::vector<core::Action> asked = {core::Action::kCarryDrinks, core::Action::kMoppingTheFloor,
                                           core::Action::kVacuumCleaning};
  SlotScoresToProto(scores, asked, &out);
  ASSERT_EQ(out.size(), 2);  // mopping has no value
  EXPECT_EQ(out[0].action(), grace::v1::ACTION_CARRY_DRINKS);
  EXPECT_DOUBLE_EQ(out[0].score(), 2.5);
  EXPECT_EQ(out[1].action(), grace::v1::ACTION_VACUUM_CLEANING);
  ActionScores all;
  SlotScoresToProto(scores, &all);
  ASSERT_EQ(all.size(), 2);
  EXPECT_EQ(all[0].action(), grace::v1::ACTION_VACUUM_CLEANING);  // slot order
}

TEST(ReadAnsweredScores, TakesWhatTheSceneHasAndLeavesGaps) {
  core::SlotScores scores(core::DatasetKind::kMannersDb, false);
  google::protobuf::RepeatedPtrField<grace::v1::ActionLlmScore> answer;
  auto add = [&](int action, double score) {
    auto* s = answer.Add();
    s->set_action(static_cast<grace::v1::Action>(action));
    s->set_expected_score(score);
  };
  add(grace::v1::ACTION_CARRY_DRINKS, 3.25);
  add(grace::v1::ACTION_CLEANING, 2.0);  // not in an arrow scene
  add(0, 2.0);
  add(99, 2.0);
  add(grace::v1::ACTION_MOPPING_THE_FLOOR, std::nan(""));
  ReadAnsweredScores(answer, &scores);
  EXPECT_EQ(scores.Get(core::Action::kCarryDrinks), 3.25);
  EXPECT_FALSE(scores.Get(core::Action::kMoppingTheFloor).has_value());
  EXPECT_EQ(scores.FirstMissing(), core::Action::kVacuumCleaning);
  ActionScores corrected = Scores(core::SceneActions(core::DatasetKind::kMannersDb, false));
  ReadAnsweredScores(corrected, &scores);
  EXPECT_FALSE(scores.FirstMissing().has_value());
  EXPECT_EQ(scores.Get(core::Action::kCarryDrinks), 3.0);  // the later answer wins
}

}  // namespace
}  // namespace grace::api
