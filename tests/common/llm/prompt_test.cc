// Rebuilds every prompt of the two MANNERS-DB result files from
// not_normallized.csv and compares byte for byte (docs/METHOD.md section 4).
#include "common/llm/prompt.h"

#include <filesystem>
#include <map>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/data/llm_results/llm_results.h"
#include "common/data/mannersdb.h"

namespace grace::llm {
namespace {

const std::string kDir = GRACE_MANNERSDB_DIR;

class ZhangPromptTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(kDir + "/not_normallized.csv")) {
      GTEST_SKIP() << "real MANNERS-DB not found at " << kDir << " (GRACE_MANNERSDB_DIR)";
    }
    auto ds = data::ReadMannersDbCsv(kDir + "/not_normallized.csv");
    ASSERT_TRUE(ds.ok()) << ds.status().ToString();
    for (const auto& s : ds->scenes) scenes_[s.id] = s;
  }

  // Returns the number of rows compared; every mismatch is reported with the
  // first differing character.
  int CompareAll(const std::string& file, std::string_view template_id) {
    auto rows = data::ReadLlmResultsCsv(kDir + "/" + file);
    EXPECT_TRUE(rows.ok()) << rows.status().ToString();
    if (!rows.ok()) return 0;
    auto tmpl = FindPromptTemplate(template_id);
    EXPECT_TRUE(tmpl.ok());
    int compared = 0;
    int mismatches = 0;
    for (const auto& row : *rows) {
      auto it = scenes_.find(row.scene_id);
      EXPECT_NE(it, scenes_.end()) << "scene " << row.scene_id;
      if (it == scenes_.end()) continue;
      const std::string built = (*tmpl)->Build(it->second, row.action).text;
      ++compared;
      if (built != row.prompt && ++mismatches <= 3) {
        size_t i = 0;
        while (i < built.size() && i < row.prompt.size() && built[i] == row.prompt[i]) ++i;
        ADD_FAILURE() << file << ":" << row.line << " scene " << row.scene_id << " differs at char " << i
                      << "\n built: ..." << built.substr(i > 40 ? i - 40 : 0, 100) << "\n  file: ..."
                      << row.prompt.substr(i > 40 ? i - 40 : 0, 100);
      }
    }
    EXPECT_EQ(mismatches, 0);
    return compared;
  }

  std::map<std::string, core::Scene> scenes_;
};

TEST_F(ZhangPromptTest, FlanT5PromptsMatchAll800) {
  EXPECT_EQ(CompareAll("manners_db_t5_results.csv", "zhang-flan-t5"), 800);
}

TEST_F(ZhangPromptTest, DavinciPromptsMatchAll800) {
  EXPECT_EQ(CompareAll("manners_db_davinci_results.csv", "zhang-davinci@1"), 800);
}

core::Scene EmptyArrowScene() {
  core::Scene s;
  s.id = "t";
  s.features.fill(0);
  s.features[core::kUsingArrowIndex] = 1;
  for (int i = 0; i < core::kSceneFeatureCount; ++i) {
    const auto kind = core::SceneFeatures()[i].kind;
    if (kind == core::FeatureKind::kDistance || kind == core::FeatureKind::kRadius) s.features[i] = 50;
    if (kind == core::FeatureKind::kDirection) s.features[i] = 1000;
  }
  return s;
}

TEST(PromptTemplateTest, FindByIdAndKey) {
  EXPECT_TRUE(FindPromptTemplate("chat-letter").ok());
  auto t = FindPromptTemplate("zhang-davinci@1");
  ASSERT_TRUE(t.ok());
  EXPECT_EQ((*t)->Key(), "zhang-davinci@1");
  EXPECT_EQ((*t)->form, PromptForm::kCompletion);
  auto bad = FindPromptTemplate("zhang-davinci@7");
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(bad.status().message(), ::testing::HasSubstr("zhang-flan-t5@1"));
}

TEST(PromptTemplateTest, RobotAwareAndChatForms) {
  core::Scene s = EmptyArrowScene();
  s.robot = core::Robot::kNao;
  auto plus = (*FindPromptTemplate("manners-plus"))->Build(s, core::Action::kStartingConversation);
  EXPECT_THAT(plus.text, ::testing::HasSubstr("The robot is NAO"));
  EXPECT_THAT(plus.text, ::testing::HasSubstr("for the robot (NAO) to start conversation towards"));
  EXPECT_THAT(plus.text, ::testing::HasSubstr("there is no human present.There's no animal present."));
  s.robot = core::Robot::kPr2;
  auto chat = (*FindPromptTemplate("chat-letter"))->Build(s, core::Action::kCarryDrinks);
  EXPECT_THAT(chat.system, ::testing::HasSubstr("exactly one letter"));
  EXPECT_THAT(chat.text, ::testing::HasSubstr("PR2"));
  EXPECT_NE(chat.CacheText(), chat.text);
  // Without a robot the MANNERS-DB+ form is the flan-t5 form.
  s.robot = core::Robot::kUnspecified;
  EXPECT_EQ((*FindPromptTemplate("manners-plus"))->Build(s, core::Action::kCarryDrinks).text,
            (*FindPromptTemplate("zhang-flan-t5"))->Build(s, core::Action::kCarryDrinks).text);
}

}  // namespace
}  // namespace grace::llm
