// grace eval interactive's library on a small generated twin (SYNTHETIC):
// the held-out split leaks neither people nor scenes, the curves have the
// shape the JSON promises, and the answers carry information (the full
// explanation beats asking nothing; a first question chosen by value of
// information is not worse than a fixed order).
#include "common/eval/interactive_eval.h"

#include <gtest/gtest.h>

#include "common/data/twin.h"

namespace grace::eval {
namespace {

TEST(InteractiveEval, CurvesOnASmallTwin) {
  data::TwinOptions t;
  t.seed = 3;
  t.scenes_per_robot = 150;
  t.scene_source = data::SceneSource::kGenerate;
  // Twin v3's default lets an explanation account for 10% of a person's
  // departure from the consensus, too little for a 25-epoch model on 150
  // scenes per robot to gain from; at 60% (where the paper's GRACE gain
  // sits, README "Reproducing the paper") the answers carry information and
  // this test checks that the evaluation sees it.
  t.explained_share = 0.6;
  auto twin = data::GenerateTwin(t);
  ASSERT_TRUE(twin.ok()) << twin.status().ToString();
  auto llm = LlmScoresFromPreset(*twin, "gpt-4o");
  ASSERT_TRUE(llm.ok()) << llm.status().ToString();
  InteractiveEvalOptions o;
  o.max_epochs = 25;
  o.ask_rates = {0, 0.5, 1};
  auto r = EvalInteractive(*twin, *llm, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const auto& j = *r;
  EXPECT_TRUE(j["synthetic"].get<bool>());
  EXPECT_GT(j["split"]["test_annotations"].get<int>(), 50);
  EXPECT_GT(j["split"]["train_annotations"].get<int>(), 300);
  for (const char* p : {"voi", "random", "fixed"}) {
    const auto& curve = j["questions"][p]["curve"];
    ASSERT_EQ(curve.size(), 5u) << p;
    EXPECT_EQ(curve[0]["questions"], 0);
    EXPECT_EQ(curve[4]["questions"], 7);
    // All seven answers are the same explanation whatever the order.
    EXPECT_NEAR(curve[4]["rmse"].get<double>(), j["questions"]["voi"]["curve"][4]["rmse"].get<double>(), 1e-9);
    EXPECT_LT(curve[4]["rmse"].get<double>(), curve[0]["rmse"].get<double>()) << p;
  }
  EXPECT_LE(j["questions"]["voi"]["curve"][1]["rmse"].get<double>(),
            j["questions"]["fixed"]["curve"][1]["rmse"].get<double>() + 0.01);
  // The oracle picks, per annotation, the answer that lowers its squared
  // error most, so no rule's first answer has a lower RMSE; every policy
  // listed has a curve and a first-question share.
  const auto& policies = j["questions"]["policies"];
  ASSERT_GE(policies.size(), 5u);
  const double oracle1 = j["questions"]["oracle"]["curve"][1]["rmse"].get<double>();
  for (const auto& name : policies) {
    const auto& p = j["questions"][name.get<std::string>()];
    ASSERT_EQ(p["curve"].size(), 5u) << name;
    EXPECT_GE(p["curve"][1]["rmse"].get<double>(), oracle1 - 1e-12) << name;
    EXPECT_NEAR(p["curve"][4]["share_of_full_gain"].get<double>(), 1.0, 1e-9) << name;
    EXPECT_EQ(p["curve"][1]["share_of_full_gain"].get<double>(), p["first_question_share_of_full_gain"].get<double>());
    int firsts = 0;
    for (const auto& it : p["first_question_by_category"].items()) firsts += it.value().get<int>();
    EXPECT_EQ(firsts, j["split"]["test_annotations"].get<int>()) << name;
  }
  EXPECT_GT(oracle1, 0.0);
  EXPECT_LT(oracle1, j["questions"]["oracle"]["curve"][0]["rmse"].get<double>());
  EXPECT_EQ(j["questions"]["voi_first_question_by_category"], j["questions"]["voi"]["first_question_by_category"]);
  // Both calibrations were fitted (the twin has explanations) and scored
  // on the held-out people beside the head's own probabilities.
  const auto& cal = j["answer_calibration"];
  for (const char* m : {"head", "temperature", "three_way"}) {
    ASSERT_TRUE(cal.contains(m)) << m << " " << cal.dump();
    const double ece = cal[m]["binary"]["ece"].get<double>();
    EXPECT_GE(ece, 0.0) << m;
    EXPECT_LE(ece, 1.0) << m;
    EXPECT_GT(cal[m]["neither"]["n"].get<int>(), 0) << m;
  }
  // The head never predicts "neither", so its neither ECE is the held-out
  // share of neither answers, which the three-way fit models.
  EXPECT_LT(cal["three_way"]["neither"]["ece"].get<double>(), cal["head"]["neither"]["ece"].get<double>());
  ASSERT_TRUE(j["questions"].contains("voi_three_way"));
  ASSERT_TRUE(j["questions"].contains("voi_squared"));
  ASSERT_TRUE(j["questions"].contains("answer_oracle"));
  // Asking everybody the same category is one of the rules the oracle bounds.
  ASSERT_EQ(j["questions"]["same_first_question_for_everybody"].size(), 7u);
  for (const auto& it : j["questions"]["same_first_question_for_everybody"].items())
    EXPECT_GE(it.value()["rmse"].get<double>(), oracle1 - 1e-12) << it.key();
  ASSERT_FALSE(j["memory"]["curve"].empty());
  EXPECT_EQ(j["memory"]["curve"][0]["hit_rate"].get<double>(), 0.0);  // nothing remembered yet
  const auto& budget = j["ask_budget"]["curve"];
  ASSERT_EQ(budget.size(), 3u);
  // Nobody asks: the LLM scores; everybody: every scene corrected.
  EXPECT_NEAR(budget[0]["rmse"].get<double>(), j["questions"]["llm_scores"]["rmse"].get<double>(), 1e-9);
  EXPECT_NEAR(budget[2]["rmse"].get<double>(), j["questions"]["voi"]["curve"][4]["rmse"].get<double>(), 1e-9);
  EXPECT_GE(j["ask_budget"]["paper_ask_rate"].get<double>(), 0.0);
  EXPECT_LE(j["ask_budget"]["paper_ask_rate"].get<double>(), 1.0);
}

TEST(InteractiveEval, RefusesDataWithoutAnnotatorExplanations) {
  data::Dataset d;
  d.scenes.resize(3);
  LlmScores llm;
  llm.per_scene.resize(3);
  EXPECT_EQ(EvalInteractive(d, llm, {}).status().code(), StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace grace::eval
