#include "common/data/llm_results/llm_results.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "common/data/mannersdb.h"
#include "tests/common/data/test_util.h"

namespace grace::data {
namespace {

using testing::MannersDbFile;
using testing::TempDir;

class LlmResultsReal : public ::testing::TestWithParam<const char*> {};

TEST_P(LlmResultsReal, ReadsAllRowsAndMapsActions) {
  GRACE_SKIP_WITHOUT_MANNERSDB();
  auto rows = ReadLlmResultsCsv(MannersDbFile(GetParam()));
  ASSERT_TRUE(rows.ok()) << rows.status().ToString();
  ASSERT_EQ(rows->size(), 800u);
  auto all = ReadMannersDbCsv(MannersDbFile("not_normallized.csv"));
  ASSERT_TRUE(all.ok());
  std::map<std::string, bool> circle_of;
  for (const auto& s : all->scenes) circle_of[s.id] = s.using_circle();
  std::map<std::string, int> per_scene;
  std::map<core::Action, int> per_action;
  for (const auto& r : *rows) {
    ++per_scene[r.scene_id];
    ++per_action[r.action];
    ASSERT_TRUE(circle_of.count(r.scene_id)) << r.scene_id;
    // The 8th action follows the scene kind in not_normallized.csv.
    if (r.action == core::Action::kCleaning) {
      EXPECT_TRUE(circle_of[r.scene_id]) << "line " << r.line;
    }
    if (r.action == core::Action::kStartingConversation) {
      EXPECT_FALSE(circle_of[r.scene_id]) << "line " << r.line;
    }
    double sum = 0;
    for (double p : r.probs) {
      EXPECT_GE(p, 0.0);
      EXPECT_LE(p, 1.0);
      sum += p;
    }
    EXPECT_NEAR(sum, r.sum_of_prob, 1e-6) << "line " << r.line;
    EXPECT_GE(ExpectedScore(r.probs), 1.0);
    EXPECT_LE(ExpectedScore(r.probs), 5.0);
    EXPECT_NE(r.prompt.find('\n'), std::string::npos) << "prompts are multi-line";
  }
  EXPECT_EQ(per_scene.size(), 100u);
  for (const auto& [id, n] : per_scene) EXPECT_EQ(n, 8) << id;
  for (int a = 1; a <= 7; ++a) EXPECT_EQ(per_action[static_cast<core::Action>(a)], 100);
  EXPECT_EQ(per_action[core::Action::kCleaning] + per_action[core::Action::kStartingConversation], 100);
  EXPECT_GT(per_action[core::Action::kCleaning], 0);
  EXPECT_GT(per_action[core::Action::kStartingConversation], 0);
  // Lines account for the multi-line prompts: the second row starts after
  // the first row's lines.
  EXPECT_EQ((*rows)[0].line, 2);
  EXPECT_GT((*rows)[1].line, 3);
}

INSTANTIATE_TEST_SUITE_P(Files, LlmResultsReal,
                         ::testing::Values("manners_db_t5_results.csv", "manners_db_davinci_results.csv"));

TEST(LlmResultsMalformed, BadProbabilityNamesLineAndColumn) {
  TempDir dir;
  const std::string path = dir.Write(
      "r.csv",
      "stamp_id,prompt,action,A,B,C,D,E,sum of prob\n"
      "1,\"Scenario: x.\nQuestion: rate it to vacuum clean\",Vacuum cleaning,0.1,0.2,0.3,0.2,0.2,1.0\n"
      "1,\"Scenario: x.\nQuestion: y\",Mopping the floor,0.1,abc,0.3,0.2,0.2,1.0\n");
  auto rows = ReadLlmResultsCsv(path);
  ASSERT_FALSE(rows.ok());
  EXPECT_NE(rows.status().message().find("r.csv:5: column 'B' (5): 'abc' is not a number"), std::string::npos)
      << rows.status().message();
}

TEST(LlmResultsMalformed, UnresolvableEighthAction) {
  TempDir dir;
  const std::string path = dir.Write("r.csv",
                                     "stamp_id,prompt,action,A,B,C,D,E,sum of prob\n"
                                     "1,\"no verb here\",Cleaning (Picking up stuff) / Starting "
                                     "conversation,0.1,0.2,0.3,0.2,0.2,1.0\n");
  auto rows = ReadLlmResultsCsv(path);
  ASSERT_FALSE(rows.ok());
  EXPECT_NE(rows.status().message().find("r.csv:2: column 'prompt' (2)"), std::string::npos)
      << rows.status().message();
}

TEST(LlmResultsMalformed, MissingColumn) {
  TempDir dir;
  auto rows = ReadLlmResultsCsv(dir.Write("r.csv", "stamp_id,prompt,action,A,B,C,D,sum of prob\n"));
  ASSERT_FALSE(rows.ok());
  EXPECT_NE(rows.status().message().find("missing column 'E'"), std::string::npos);
}

}  // namespace
}  // namespace grace::data
