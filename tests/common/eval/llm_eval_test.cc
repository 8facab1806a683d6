// Real-data anchors of Table II: Zhang et al.'s scene-mean RMSE of the real
// flan-t5-xxl and text-davinci-003 outputs (0.7390 and 0.7370, published).
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "common/data/llm_results/llm_results.h"
#include "common/data/mannersdb.h"
#include "common/eval/llm_eval.h"
#include "common/eval/llm_scores.h"

namespace grace::eval {
namespace {

const std::string kDir = GRACE_MANNERSDB_DIR;

double SceneMean(const std::string& file, bool renormalize) {
  auto ds = data::ReadMannersDbCsv(kDir + "/not_normallized.csv");
  EXPECT_TRUE(ds.ok()) << ds.status().ToString();
  auto rows = data::ReadLlmResultsCsv(kDir + "/" + file);
  EXPECT_TRUE(rows.ok()) << rows.status().ToString();
  auto llm = LlmScoresFromResults(*ds, *rows, file, renormalize);
  EXPECT_TRUE(llm.ok()) << llm.status().ToString();
  EXPECT_EQ(llm->scenes_with_scores(), 100);
  const auto ev = EvaluateLlm(*ds, *llm, {});
  EXPECT_EQ(ev.scene_action_pairs, 800);
  EXPECT_EQ(ev.rows.size(), 1u);
  EXPECT_EQ(ev.rows[0].scenes, 100);
  return ev.scene_mean_rmse;
}

class RealAnchorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(kDir + "/not_normallized.csv"))
      GTEST_SKIP() << "real MANNERS-DB not found at " << kDir;
  }
};

TEST_F(RealAnchorTest, FlanT5SceneMeanRmseIsPublished) {
  EXPECT_NEAR(SceneMean("manners_db_t5_results.csv", true), 0.7390, 5e-5);
}

TEST_F(RealAnchorTest, DavinciSceneMeanRmseIsPublished) {
  EXPECT_NEAR(SceneMean("manners_db_davinci_results.csv", true), 0.7370, 5e-5);
}

TEST_F(RealAnchorTest, RawProbabilitiesDoNotGiveThePublishedNumber) {
  // Davinci's stored probabilities sum well below 1; without renormalising
  // the scene-mean RMSE is 0.7159, so the published 0.7370 is renormalised.
  EXPECT_GT(std::abs(SceneMean("manners_db_davinci_results.csv", false) - 0.7370), 0.01);
}

}  // namespace
}  // namespace grace::eval
