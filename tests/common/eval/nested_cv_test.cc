#include "common/eval/nested_cv.h"

#include <atomic>
#include <filesystem>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "common/data/mannersdb.h"
#include "common/eval/gate_training.h"
#include "common/eval/weak_labels.h"

namespace grace::eval {
namespace {

using ml::GateFamily;
using ml::GateFamilyName;

void NoisyData(Eigen::MatrixXd* x, std::vector<int>* y) {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> noise(0.0, 1.0);
  const int n = 150;
  x->resize(n, 4);
  y->clear();
  for (int i = 0; i < n; ++i) {
    const int label = i % 3 == 0 ? 1 : 0;
    for (int j = 0; j < 4; ++j) (*x)(i, j) = noise(rng) + (j == 0 ? 1.5 * label : 0.0);
    y->push_back(label);
  }
}

NestedCvOptions Small() {
  NestedCvOptions o;
  o.outer_folds = 3;
  o.inner_folds = 3;
  o.candidates = 3;
  o.seed = 5;
  return o;
}

TEST(NestedCvTest, FoldsAreStratifiedAndInnerFoldsNeverSeeTheOuterTestFold) {
  Eigen::MatrixXd x;
  std::vector<int> y;
  NoisyData(&x, &y);
  StatusOr<NestedCvResult> r = RunNestedCv({GateFamily::kLr, false}, x, y, Small());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->outer.size(), 3u);
  std::multiset<int> tested;
  for (const OuterFoldResult& o : r->outer) {
    const std::set<int> test(o.fold.test.begin(), o.fold.test.end());
    tested.insert(o.fold.test.begin(), o.fold.test.end());
    int positives = 0;
    for (int i : o.fold.test) positives += y[i];
    EXPECT_NEAR(positives, 50.0 / 3, 1.0);  // 50 uncertain over 3 folds
    ASSERT_EQ(o.search.folds.size(), 3u);
    std::multiset<int> inner_tested;
    for (const data::Fold& f : o.search.folds) {
      for (int i : f.train) EXPECT_FALSE(test.count(i)) << "inner train row " << i << " is in the outer test fold";
      for (int i : f.test) EXPECT_FALSE(test.count(i)) << "inner test row " << i << " is in the outer test fold";
      inner_tested.insert(f.test.begin(), f.test.end());
    }
    EXPECT_EQ(std::vector<int>(inner_tested.begin(), inner_tested.end()), o.fold.train);
  }
  EXPECT_EQ(tested.size(), y.size());
  EXPECT_EQ(std::set<int>(tested.begin(), tested.end()).size(), y.size());
}

TEST(NestedCvTest, MetricsAreMeansOfFoldsAndIndependentOfThreads) {
  Eigen::MatrixXd x;
  std::vector<int> y;
  NoisyData(&x, &y);
  NestedCvOptions one = Small();
  one.threads = 1;
  NestedCvOptions two = Small();
  two.threads = 2;
  std::atomic<int64_t> counted{0};
  two.on_fits_done = [&](int64_t n) { counted += n; };
  for (GateFamily f : {GateFamily::kKnn, GateFamily::kRf}) {
    StatusOr<NestedCvResult> a = RunNestedCv({f, true}, x, y, one);
    counted = 0;
    StatusOr<NestedCvResult> b = RunNestedCv({f, true}, x, y, two);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(counted.load(), NestedCvFitCount({f, true}, two));
    double sum = 0;
    for (size_t k = 0; k < a->outer.size(); ++k) {
      EXPECT_EQ(a->outer[k].balanced_accuracy, b->outer[k].balanced_accuracy);
      EXPECT_EQ(a->outer[k].search.best, b->outer[k].search.best);
      sum += a->outer[k].balanced_accuracy;
    }
    EXPECT_NEAR(a->balanced_accuracy.mean, sum / 3, 1e-12);
    // The signal is real: better than chance.
    EXPECT_GT(a->balanced_accuracy.mean, 0.6) << GateFamilyName(f);
  }
}

TEST(NestedCvTest, RefusesTooFewRowsPerClass) {
  Eigen::MatrixXd x = Eigen::MatrixXd::Random(20, 2);
  std::vector<int> y(20, 0);
  y[0] = y[1] = 1;
  EXPECT_EQ(RunNestedCv({GateFamily::kLr, false}, x, y, Small()).status().code(), StatusCode::kInvalidArgument);
}

// A small-configuration run on the real data: LR, 3 candidates, 5 x 5.
TEST(NestedCvTest, RealMannersDbSmallRun) {
  const std::string path = std::string(GRACE_MANNERSDB_DIR) + "/not_normallized.csv";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "real MANNERS-DB not found at " << path;
  StatusOr<data::Dataset> ds = data::ReadMannersDbCsv(path);
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  StatusOr<WeakLabels> w = ComputeWeakLabels(*ds);
  ASSERT_TRUE(w.ok());
  EXPECT_EQ(w->count[0] + w->count[1], 750);
  // The uncertain cluster is the smaller one on MANNERS-DB (about 38%).
  EXPECT_GT(w->count[1], 200);
  EXPECT_LT(w->count[1], 350);
  EXPECT_GT(w->mean_log_var[1], w->mean_log_var[0]);
  NestedCvOptions o;
  o.candidates = 3;
  StatusOr<NestedCvResult> r = RunNestedCv({GateFamily::kLr, false}, SceneFeatureMatrix(*ds), w->label, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_GT(r->balanced_accuracy.mean, 0.55);
  EXPECT_LT(r->balanced_accuracy.mean, 0.75);
}

}  // namespace
}  // namespace grace::eval
