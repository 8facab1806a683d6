#include "common/eval/kmeans.h"

#include <random>

#include <gtest/gtest.h>

#include "common/data/dataset.h"
#include "common/eval/weak_labels.h"

namespace grace::eval {
namespace {

Eigen::MatrixXd Blobs(const std::vector<Eigen::Vector2d>& centres, int per, double spread, uint64_t seed,
                      std::vector<int>* truth) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, spread);
  Eigen::MatrixXd x(centres.size() * per, 2);
  for (size_t c = 0; c < centres.size(); ++c) {
    for (int i = 0; i < per; ++i) {
      x.row(c * per + i) = centres[c].transpose() + Eigen::RowVector2d(noise(rng), noise(rng));
      truth->push_back(static_cast<int>(c));
    }
  }
  return x;
}

TEST(KMeansTest, RecoversWellSeparatedClusters) {
  std::vector<int> truth;
  const Eigen::MatrixXd x = Blobs({{0, 0}, {10, 10}, {-10, 10}}, 40, 0.5, 1, &truth);
  KMeansOptions opt;
  opt.k = 3;
  opt.restarts = 5;
  StatusOr<KMeansResult> r = KMeansPlusPlus(x, opt);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  // Same partition up to relabelling: points of one true cluster share one label.
  for (int c = 0; c < 3; ++c) {
    const int label = r->assignment[c * 40];
    for (int i = 0; i < 40; ++i) EXPECT_EQ(r->assignment[c * 40 + i], label);
  }
  EXPECT_NE(r->assignment[0], r->assignment[40]);
  EXPECT_NE(r->assignment[40], r->assignment[80]);
  EXPECT_NE(r->assignment[0], r->assignment[80]);
  // Inertia = sum of squared distances to assigned centroids.
  double inertia = 0;
  for (int i = 0; i < x.rows(); ++i) inertia += (x.row(i) - r->centroids.row(r->assignment[i])).squaredNorm();
  EXPECT_NEAR(r->inertia, inertia, 1e-9);
}

TEST(KMeansTest, SameSeedSameResultAndMoreRestartsNeverWorse) {
  std::vector<int> truth;
  const Eigen::MatrixXd x = Blobs({{0, 0}, {3, 0}, {0, 3}, {3, 3}}, 25, 1.0, 2, &truth);
  KMeansOptions opt;
  opt.k = 4;
  opt.restarts = 1;
  opt.seed = 7;
  StatusOr<KMeansResult> a = KMeansPlusPlus(x, opt), b = KMeansPlusPlus(x, opt);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->assignment, b->assignment);
  opt.restarts = 20;
  StatusOr<KMeansResult> many = KMeansPlusPlus(x, opt);
  ASSERT_TRUE(many.ok());
  // The first restart of the 20 is the single run above, so best-of-20 <= it.
  EXPECT_LE(many->inertia, a->inertia + 1e-12);
}

TEST(KMeansTest, RejectsBadInput) {
  KMeansOptions opt;
  opt.k = 3;
  EXPECT_EQ(KMeansPlusPlus(Eigen::MatrixXd::Zero(2, 2), opt).status().code(), StatusCode::kInvalidArgument);
  Eigen::MatrixXd nan = Eigen::MatrixXd::Zero(5, 2);
  nan(1, 1) = std::nan("");
  opt.k = 2;
  EXPECT_EQ(KMeansPlusPlus(nan, opt).status().code(), StatusCode::kInvalidArgument);
}

// A dataset where scenes 0..5 have identical scores (variance 0) and scenes
// 6..9 have widely spread scores.
data::Dataset AgreeDisagreeDataset() {
  data::Dataset ds;
  ds.kind = core::DatasetKind::kMannersDb;
  for (int s = 0; s < 10; ++s) {
    core::Scene scene;
    scene.id = "s" + std::to_string(s);
    scene.features[core::kUsingCircleIndex] = 1;
    ds.scenes.push_back(scene);
    for (int a = 0; a < 4; ++a) {
      data::Annotation ann;
      ann.scene_index = s;
      const double v = s < 6 ? 3.0 : (a % 2 == 0 ? 1.0 : 5.0) ;
      ann.scores.assign(8, v);
      ds.annotations.push_back(ann);
    }
  }
  return ds;
}

TEST(WeakLabelsTest, LowVarianceClusterIsCertain) {
  StatusOr<WeakLabels> w = ComputeWeakLabels(AgreeDisagreeDataset(), 5, 3);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  for (int s = 0; s < 10; ++s) EXPECT_EQ(w->label[s], s < 6 ? 0 : 1) << "scene " << s;
  EXPECT_EQ(w->count[0], 6);
  EXPECT_EQ(w->count[1], 4);
  EXPECT_LT(w->centroids.row(0).mean(), w->centroids.row(1).mean());
  // Certain scenes: log(0 + eps) in every slot; uncertain: sample variance of
  // {1,5,1,5} = 16/3.
  EXPECT_NEAR(w->mean_log_var[0], std::log(kLogVarianceEpsilon), 1e-12);
  EXPECT_NEAR(w->mean_log_var[1], std::log(16.0 / 3.0 + kLogVarianceEpsilon), 1e-12);
  EXPECT_NEAR(w->std_log_var[0], 0.0, 1e-12);
  EXPECT_NEAR(w->variances(7, 0), 16.0 / 3.0, 1e-12);
}

TEST(WeakLabelsTest, OrderingDoesNotDependOnSeed) {
  for (uint64_t seed : {0, 1, 2, 3, 4}) {
    StatusOr<WeakLabels> w = ComputeWeakLabels(AgreeDisagreeDataset(), 1, seed);
    ASSERT_TRUE(w.ok());
    EXPECT_EQ(w->label[0], 0) << "seed " << seed;
    EXPECT_EQ(w->label[9], 1) << "seed " << seed;
  }
}

TEST(WeakLabelsTest, RejectsMismatchedScores) {
  data::Dataset ds = AgreeDisagreeDataset();
  ds.annotations[3].scores.resize(5);
  EXPECT_EQ(ComputeWeakLabels(ds).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace grace::eval
