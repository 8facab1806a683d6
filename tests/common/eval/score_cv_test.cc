// Table III's runner: the thread pool gives the same numbers as one by one.
#include "common/eval/score_cv.h"

#include <vector>

#include <gtest/gtest.h>

#include "common/data/twin.h"
#include "common/eval/llm_scores.h"

namespace grace::eval {
namespace {

// The pool (one task per approach and outer fold, longest first) gives the
// same numbers as evaluating the approaches one by one.
TEST(EvaluateApproachesTest, PoolMatchesOneByOne) {
  data::TwinOptions to;
  to.seed = 3;
  to.scenes_per_robot = 12;
  to.scene_source = data::SceneSource::kGenerate;
  auto ds = data::GenerateTwin(to);
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  auto llm = LlmScoresFromPreset(*ds, "gpt-4o");
  ASSERT_TRUE(llm.ok()) << llm.status().ToString();
  EvalOptions o;
  o.outer_folds = 3;
  o.inner_folds = 3;
  o.train.max_epochs = 3;
  const std::vector<ApproachJob> jobs = {
      {Approach::kMlp, nullptr}, {Approach::kRawLlm, &*llm}, {Approach::kAe, &*llm}, {Approach::kGrace, &*llm}};
  const auto pooled = EvaluateApproaches(*ds, jobs, o, 3);
  ASSERT_EQ(pooled.size(), jobs.size());
  for (size_t j = 0; j < jobs.size(); ++j) {
    auto one = EvaluateApproach(*ds, jobs[j].llm, jobs[j].approach, o);
    ASSERT_TRUE(one.ok()) << one.status().ToString();
    ASSERT_TRUE(pooled[j].ok()) << pooled[j].status().ToString();
    EXPECT_EQ(pooled[j]->approach, jobs[j].approach);
    EXPECT_EQ(pooled[j]->fold_rmse, one->fold_rmse) << ApproachName(jobs[j].approach);
    EXPECT_EQ(pooled[j]->scores.pcc, one->scores.pcc) << ApproachName(jobs[j].approach);
    EXPECT_EQ(pooled[j]->annotations, one->annotations);
    EXPECT_EQ(pooled[j]->fold_rmse.size(), 3u);
  }
  // An approach that cannot run reports its error in its own slot.
  const auto failed = EvaluateApproaches(*ds, {{Approach::kAe, nullptr}}, o, 2);
  ASSERT_EQ(failed.size(), 1u);
  EXPECT_FALSE(failed[0].ok());
}

}  // namespace
}  // namespace grace::eval
