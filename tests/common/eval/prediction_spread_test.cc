// What an (RMSE, PCC, CCC) triple says about its predictions' spread: the
// algebra on known data, the bound on the targets' std, bad input, and the
// identity on predictions the project's own models make.
#include "common/eval/prediction_spread.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "common/data/twin.h"
#include "common/eval/llm_scores.h"
#include "common/eval/regression_metrics.h"
#include "common/eval/score_cv.h"
#include "common/eval/score_training.h"

namespace grace::eval {
namespace {

// The triple's sp is the predictions' std, for any data (the identity uses
// nothing but population moments).
void ExpectIdentity(const std::vector<double>& t, const std::vector<double>& p, double tolerance) {
  const auto s = SpreadFromTriple(Rmse(t, p), Pearson(t, p), Concordance(t, p), StdDev(t));
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_NEAR(s->sp, StdDev(p), tolerance);
  EXPECT_NEAR(s->k, StdDev(p) / StdDev(t), tolerance);
  EXPECT_NEAR(s->offset2, (Mean(t) - Mean(p)) * (Mean(t) - Mean(p)), tolerance);
}

TEST(PredictionSpreadTest, TripleGivesThePredictionsStd) {
  ExpectIdentity({1, 2, 3, 4, 5}, {2, 2, 4, 4, 6}, 1e-12);
  ExpectIdentity({1, 5, 2, 4, 3, 3, 1}, {2.5, 3.9, 2.2, 3.1, 3.0, 2.8, 2.6}, 1e-12);
}

TEST(PredictionSpreadTest, MseOptimalShrinkageGivesKEqualToPcc) {
  // p = mean + rho * (t - mean) * sd ratio: the least-squares line of t on
  // a noisy copy shrinks to k = PCC; build it exactly: t = x + e with x, e
  // orthogonal, p = x, so cov(t, p) = var(p) and k = PCC.
  const std::vector<double> x = {1, -1, 1, -1, 2, -2, 0, 0};
  const std::vector<double> e = {1, 1, -1, -1, 0, 0, 2, -2};
  std::vector<double> t, p;
  for (size_t i = 0; i < x.size(); ++i) {
    t.push_back(3 + x[i] + e[i]);
    p.push_back(3 + x[i]);
  }
  const auto s = SpreadFromTriple(Rmse(t, p), Pearson(t, p), Concordance(t, p), StdDev(t));
  ASSERT_TRUE(s.ok());
  EXPECT_NEAR(s->k, Pearson(t, p), 1e-12);
  EXPECT_NEAR(s->offset2, 0, 1e-12);
}

TEST(PredictionSpreadTest, TargetStdBound) {
  // The paper's AE with GPT-4o (Table III): possible up to sy ~1.343, and
  // the rounding box widens that; at the bound the offset is 0.
  const auto exact = PossibleTargetStd(1.21, 0.47, 0.43);
  ASSERT_TRUE(exact.ok());
  EXPECT_NEAR(exact->hi, 1.343, 0.001);
  const auto at_hi = SpreadFromTriple(1.21, 0.47, 0.43, exact->hi);
  ASSERT_TRUE(at_hi.ok());
  EXPECT_NEAR(at_hi->offset2, 0, 1e-9);
  const auto at_lo = SpreadFromTriple(1.21, 0.47, 0.43, exact->lo);
  EXPECT_NEAR(at_lo->offset2, 0, 1e-9);
  EXPECT_LT(SpreadFromTriple(1.21, 0.47, 0.43, exact->hi + 0.01)->offset2, 0);
  EXPECT_GT(SpreadFromTriple(1.21, 0.47, 0.43, exact->hi - 0.01)->offset2, 0);
  const auto boxed = PossibleTargetStd(1.21, 0.47, 0.43, 0.005);
  ASSERT_TRUE(boxed.ok());
  EXPECT_GT(boxed->hi, exact->hi);
  EXPECT_LT(boxed->lo, exact->lo);
  // Every triple in the box lies inside the boxed range.
  for (double dr : {-0.005, 0.0, 0.005})
    for (double dp : {-0.005, 0.0, 0.005})
      for (double dc : {-0.005, -0.0025, 0.0, 0.0025, 0.005}) {
        const auto e = PossibleTargetStd(1.21 + dr, 0.47 + dp, 0.43 + dc);
        ASSERT_TRUE(e.ok());
        EXPECT_LE(e->hi, boxed->hi + 1e-12);
        EXPECT_GE(e->lo, boxed->lo - 1e-12);
      }
}

TEST(PredictionSpreadTest, BadInputNamesTheArgument) {
  EXPECT_NE(SpreadFromTriple(0, 0.4, 0.3, 1.3).status().message().find("rmse"), std::string::npos);
  EXPECT_NE(SpreadFromTriple(1.2, -0.1, 0.3, 1.3).status().message().find("pcc"), std::string::npos);
  EXPECT_NE(SpreadFromTriple(1.2, 0.4, 1.0, 1.3).status().message().find("ccc"), std::string::npos);
  EXPECT_NE(SpreadFromTriple(1.2, 0.3, 0.4, 1.3).status().message().find("above pcc"), std::string::npos);
  EXPECT_NE(SpreadFromTriple(1.2, 0.4, 0.3, 0).status().message().find("sy"), std::string::npos);
  EXPECT_NE(SpreadFromTriple(1.2, 0.4, 0.3, NAN).status().message().find("sy"), std::string::npos);
  EXPECT_FALSE(PossibleTargetStd(1.2, 0.4, 0.3, -1).ok());
  EXPECT_FALSE(PossibleTargetStd(1.2, 0.3, 0.4, 0.005).ok());
  // CCC = PCC is possible (one target std only); the box's CCC > PCC corner is left out.
  const auto edge = PossibleTargetStd(1.2, 0.40, 0.40);
  ASSERT_TRUE(edge.ok());
  EXPECT_NEAR(edge->lo, edge->hi, 1e-12);
  EXPECT_TRUE(PossibleTargetStd(1.2, 0.40, 0.40, 0.005).ok());
}

// On the project's own Table III predictions (AE and GRACE trained on a
// small twin): the std the triple implies is the predictions' std, exactly
// with the pooled RMSE, and within 0.01 with the mean of the folds' RMSE
// that Table III prints.
TEST(PredictionSpreadTest, IdentityHoldsOnTheProjectsPredictions) {
  data::TwinOptions to;
  to.seed = 5;
  to.scenes_per_robot = 15;
  to.scene_source = data::SceneSource::kGenerate;
  auto ds = data::GenerateTwin(to);
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  auto llm = LlmScoresFromPreset(*ds, "gpt-4o");
  ASSERT_TRUE(llm.ok());
  EvalOptions o;
  o.outer_folds = 3;
  o.inner_folds = 3;
  o.train.max_epochs = 4;
  for (Approach a : {Approach::kAe, Approach::kGrace, Approach::kRawLlm}) {
    auto r = EvaluateApproach(*ds, &*llm, a, o);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    const RegressionScores& s = r->scores;
    EXPECT_NEAR(s.truth_std, PooledScoreStd(*ds, Participating(*ds, &*llm, a)), 1e-12);
    const auto pooled = SpreadFromTriple(s.rmse_pooled, s.pcc, s.ccc, s.truth_std);
    ASSERT_TRUE(pooled.ok()) << pooled.status().ToString();
    EXPECT_NEAR(pooled->sp, s.pred_std, 1e-9) << ApproachName(a);
    const auto folds = SpreadFromTriple(s.rmse, s.pcc, s.ccc, s.truth_std);
    ASSERT_TRUE(folds.ok());
    EXPECT_NEAR(folds->sp, s.pred_std, 0.01) << ApproachName(a);
  }
}

}  // namespace
}  // namespace grace::eval
